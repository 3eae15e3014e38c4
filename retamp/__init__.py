"""retamp: dataset generation for multi-robot task and motion re-planning."""

__version__ = "0.1.0"

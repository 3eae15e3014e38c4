"""The ``retamp`` console script."""

"""Training defaults the CLI and the training worker share; importing this loads neither torch nor the planner."""

ENSEMBLE_MEMBERS = 5
"""Networks trained from successive seeds whose mean prediction the registered model learns to predict
(``TrainParams.members``): one network's ranking moves a lot with its seed on datasets of tens of
configurations; the mean of five ranked better than its first member on every held-out configuration
compared."""
DISTILL_CANDIDATES = 20
"""Drawn candidates per training configuration the distilled network also learns from (labelled by the
ensemble), by default."""

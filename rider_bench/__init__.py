"""rider-bench: a benchmark suite reproducing RIDER against its baselines."""

__version__ = "0.1.0"

"""Record-and-replay tooling around MCAP logs for a camera-based zero-speed detector."""

__all__ = ["__version__"]

__version__ = "0.1.0"

"""BurrowLab: experiment operations for a burrowing snake robot."""

__version__ = "0.1.0"

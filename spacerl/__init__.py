"""spacerl: the reference implementation of SPACE and the safe-RL methods it is compared with."""

__version__ = "0.1.0"

"""adavlg client SDK: the v1 wire contract (``adavlg.v1``), numpy codecs and ``GraspClient``."""

__version__ = "0.1.0"

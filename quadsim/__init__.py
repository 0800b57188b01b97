"""quadsim: guidance and control of a quadrotor towards a moving land platform, on MuJoCo."""

__version__ = "0.1.0"

"""activeeye_drake: guiding a robot arm with an active, uncalibrated stereo head,
simulated in Drake."""

__version__ = "0.1.0"

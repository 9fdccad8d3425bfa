"""Figures of a run: time-series and rig figures, the animation and the HTML report.
They consume named series only and hold no physics."""

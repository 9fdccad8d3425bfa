"""Configuration: scenario files and presets, overrides and validation, the key
reference (``python -m mtbsim.app.config.keys``) and the optional extras."""

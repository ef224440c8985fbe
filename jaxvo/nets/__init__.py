"""The VO network: DepthNet, PoseNet and MaskNet behind a pure init/apply boundary (model.py)."""

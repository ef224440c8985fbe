"""jaxvo: self-supervised deep visual odometry with online meta-adaptation, in JAX.

A functional reimplementation of Li et al., "Self-Supervised Deep Visual Odometry with
Online Adaptation" (CVPR 2020).
"""

__version__ = "0.1.0"

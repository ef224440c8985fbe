"""Self-supervised losses: photometric (SSIM, L1, mask), smoothness, and their combination."""

from jaxvo.losses.objective import ScaleTerms, self_supervised_loss
from jaxvo.losses.photometric import appearance_loss, mask_regulariser, masked_mean, ssim
from jaxvo.losses.smoothness import edge_aware_smoothness

__all__ = ["ScaleTerms", "appearance_loss", "edge_aware_smoothness", "mask_regulariser",
           "masked_mean", "self_supervised_loss", "ssim"]

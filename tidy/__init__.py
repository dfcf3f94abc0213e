"""TIDY: thermal-infrared image denoising in the Haar wavelet domain.

Heavy modules (torch, the model) are imported lazily so that ``tidy --help`` stays fast.
"""

from tidy.errors import TidyError

__version__ = "0.1.0"
__all__ = ["TidyError", "Denoiser", "VideoDenoiser", "__version__"]


def __getattr__(name):  # PEP 562 lazy attributes
    if name == "Denoiser":
        from tidy.denoiser import Denoiser

        return Denoiser
    if name == "VideoDenoiser":
        from tidy.video import VideoDenoiser

        return VideoDenoiser
    raise AttributeError(f"module 'tidy' has no attribute {name!r}")

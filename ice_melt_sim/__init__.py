"""ice_melt_sim: GPU particle simulation of melting ice (Iwasaki et al. 2010) on NVIDIA Warp."""

__version__ = "0.1.0"

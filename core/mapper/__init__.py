"""The CLIP2Shape mapper F: vision-language codes c -> shape codes z (the paper's section 4.1)."""

from core.mapper.model import CLIP2Shape, MapperConfig

__all__ = ["CLIP2Shape", "MapperConfig"]

"""Shared by the experiment scripts: reading an EXR (or any image OpenImageIO reads) as float."""
import sys

import OpenImageIO as oiio


def load(path):
    """(pixels [H, W, C] float32, channel names); exits naming the file if it cannot be read."""
    buf = oiio.ImageBuf(path)
    spec = buf.spec()
    if buf.has_error or spec.width == 0:
        sys.exit(f"{path}: cannot read ({buf.geterror()})")
    return buf.get_pixels(oiio.FLOAT).reshape(spec.height, spec.width, spec.nchannels), list(
        spec.channelnames)

"""gestalt: unknown objects in RGB-D frames by perceptual grouping (Richtsfeld 2013).

    import gestalt, numpy as np
    seg = gestalt.Segmenter.from_model()            # the installed model, or a folder of gestalt train
    frame = gestalt.Frame(points, colors)           # H x W x 3 float32 metres, H x W x 3 uint8; viewed, not copied
    result = seg.segment(frame)                     # result["labels"]: H x W uint32; result["objects"]: list of dicts

segment() releases the GIL: several Python threads segment in parallel on one Segmenter.
"""
from ._gestalt import *  # noqa: F401,F403
from ._gestalt import __doc__  # noqa: F401

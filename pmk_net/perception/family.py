"""The fiducial family every tag of the lab belongs to: AprilTag 36h11, as OpenCV decodes it,
and the marker image (with its white margin) that the simulator renders and the detector's
alignment step matches. The detector and the asset generator both import this; neither
imports the other.

>>> tag_image(3).shape == ((FAMILY_CELLS + 2) * CELL_PX,) * 2
True
"""

from __future__ import annotations

import cv2
import numpy as np

__all__ = ["FAMILY", "FAMILY_CELLS", "CELL_PX", "HALF_QUAD", "tag_dictionary", "tag_image"]

FAMILY = "apriltag-36h11"
#: cells across the black square: 6 data cells and a one-cell black border on each side
FAMILY_CELLS = 8
#: pixels a cell in the rendered texture
CELL_PX = 8
#: the quad's half side relative to the black square: one white cell beyond the border
HALF_QUAD = (FAMILY_CELLS + 2) / FAMILY_CELLS / 2.0


def tag_dictionary() -> cv2.aruco.Dictionary:
    return cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_APRILTAG_36h11)


def tag_image(tag_id: int) -> np.ndarray:
    """The marker with its white margin, grey uint8 (a square of (cells + 2) * CELL_PX)."""
    inner = cv2.aruco.generateImageMarker(tag_dictionary(), tag_id, FAMILY_CELLS * CELL_PX, 1)
    return cv2.copyMakeBorder(inner, CELL_PX, CELL_PX, CELL_PX, CELL_PX,
                              cv2.BORDER_CONSTANT, value=255)

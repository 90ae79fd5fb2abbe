"""pmk_net — Perception and Manipulation Knowledge shared by a team of robots over Zenoh.

Importing this package loads no zenoh, pybullet or cv2: those live behind
``pmk_net.transport``, ``pmk_net.sim`` and ``pmk_net.perception``.
"""

from pmk_net.errors import PmkError
from pmk_net.vocab import IOC, PMK, PROTOCOL_VERSION

__version__ = "0.1.0"
__all__ = ["IOC", "PMK", "PROTOCOL_VERSION", "PmkError", "__version__"]

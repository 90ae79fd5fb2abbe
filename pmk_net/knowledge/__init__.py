"""The pure knowledge core: the replica, its merged view and the facts' history.
Imports no zenoh, pybullet or cv2."""

from pmk_net.knowledge.history import FactHistory
from pmk_net.knowledge.merged import MergedView
from pmk_net.knowledge.replica import Impersonation, Offer, Replica, WriterState

__all__ = ["FactHistory", "Impersonation", "MergedView", "Offer", "Replica", "WriterState"]

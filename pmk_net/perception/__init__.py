"""Images in, tag detections and world-frame poses out, then the facts they assert.

The only package that imports cv2. The path is ``TagDetector`` (image → tag poses, through the
frame's ``camera2world``) → ``observe`` (tag pose → an ``Observation`` of the individual the
caller's catalogue names) → ``Tracker`` (observations → add/remove lists of a delta).
"""

from pmk_net.perception.detect import Detection, Rejection, TagDetector, TagPose
from pmk_net.perception.family import FAMILY
from pmk_net.perception.observe import (
    Observation, Perception, Sensor, TaggedObject, observation_triples, observe,
)
from pmk_net.perception.track import Tracker, TrackUpdate

__all__ = ["FAMILY", "Detection", "Rejection", "TagDetector", "TagPose", "Observation",
           "Perception", "Sensor", "TaggedObject", "observation_triples", "observe", "Tracker",
           "TrackUpdate"]

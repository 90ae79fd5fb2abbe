"""The TIAGo: its head camera, one arm on the torso's right, a base about 0.3 m in radius."""

from pmk_net.robot.build import RobotConfig
from pmk_net.vocab import IOC

CONFIG = RobotConfig(
    robot="tiago", cls="TIAGo",
    cameras={"tiago-head-camera": str(IOC.TIAGo_HeadCamera)},
    look_camera="tiago-head-camera",
    arms={str(IOC.TIAGo_Arm): "arm"},
    clearance=0.35, side_offset=-0.15,
)

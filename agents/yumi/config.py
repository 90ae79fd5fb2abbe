"""The YuMi: the lab's fixed camera and its own wrist camera; two arms named as the world names them."""

from pmk_net.robot.build import RobotConfig
from pmk_net.vocab import IOC

CONFIG = RobotConfig(
    robot="yumi", cls="YuMi",
    cameras={"fixed-camera": str(IOC.FixedCamera), "yumi-wrist-camera": str(IOC.AttachedCamera)},
    fixed_cameras=("fixed-camera",), look_camera="yumi-wrist-camera",
    arms={str(IOC.YuMi_RightArm): "right", str(IOC.YuMi_LeftArm): "left"},
)

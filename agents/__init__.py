"""The robots of this lab, each a folder with what is particular to it (``config.py``).

In the repository this folder is ``agents/``; the wheel ships it as ``pmk_net.agents``, and each
robot is an entry point of the ``pmk_net.robots`` group (``pmk robot yumi``). What every robot
does is shared code in ``pmk_net.robot``.
"""

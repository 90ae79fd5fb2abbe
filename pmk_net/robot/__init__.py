"""What every robot agent does, whatever the robot: its mission (wait for its turn, perceive,
ask PMK, plan, execute with checks, replan), its eyes, the account it prints, and resuming after
a restart. What is particular to one robot is its ``RobotConfig`` (``agents/<robot>/config.py``).

Importing this package loads nothing; ``pmk robot NAME`` (``run.py``) starts one.
"""

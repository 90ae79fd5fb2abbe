"""Starting a whole lab: the world process, the recorder and the robots, each its own process
(``pmk demo``, ``pmk up``), and the scene tools (``pmk scene``). Importing this loads nothing."""

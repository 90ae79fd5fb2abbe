"""Seeing what every robot knows: its beliefs, frames, images, plan and traffic, in Foxglove.

    model.py     what a replica believes, as things to draw (knowledge and reasoning only)
    channels.py  those views as Foxglove messages on one foxglove.Context (file and live alike)
    feed.py      knowledge traffic (and perceived frames) in, in time order -> the views out
    live.py      ``pmk view``: join a world over zenoh and serve Foxglove's WebSocket
    commands.py  the ``pmk view`` command
    layout.json  a Foxglove / Lichtblick layout with the 3D, Image, Log and Plot panels

Importing this package loads nothing heavy: ``LAYOUT`` is the layout file's path.
"""

from pathlib import Path

LAYOUT = Path(__file__).with_name("layout.json")

"""Seeing what every robot knows: its beliefs, frames, images, plan and traffic, in Foxglove.

    model.py     what a replica believes, as things to draw (pure: knowledge and reasoning only)
    feed.py      knowledge traffic (and perceived frames) in, in time order -> the views out
    foxglove.py  the views as Foxglove messages on one foxglove.Context (file and live alike)
    live.py      ``pmk view``: join a world over zenoh and serve Foxglove's WebSocket
    commands.py  the ``pmk view`` command
"""

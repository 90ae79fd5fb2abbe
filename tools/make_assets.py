"""Write the files the simulator renders, which are committed: the tag textures and quads
(pmk_net/sim/assets/tags/) and our YuMi's URDF (pmk_net/sim/assets/yumi.urdf).

    python tools/make_assets.py [TAG_DIR]

Run it after changing the tag family (pmk_net/perception/family.py) or a YuMi figure
(pmk_net/sim/yumi_urdf.py); the tests check that the committed files are what it writes.
"""

from __future__ import annotations

import sys
from pathlib import Path

from pmk_net.perception.tag_assets import ASSET_DIR, write_tag_assets
from pmk_net.sim.yumi_urdf import write


def main(argv: list[str]) -> None:
    files = write_tag_assets(Path(argv[1]) if len(argv) > 1 else ASSET_DIR)
    print(f"wrote {len(files)} tag files and {write()}")


if __name__ == "__main__":
    main(sys.argv)

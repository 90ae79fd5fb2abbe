"""The committed simulator assets are exactly what tools/make_assets.py writes: a changed tag
family or YuMi figure without regenerated files fails here."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from pmk_net.perception.tag_assets import ASSET_DIR, TAG_IDS, write_tag_assets
from pmk_net.sim.yumi_urdf import urdf

SIM_ASSETS = Path(__file__).resolve().parents[2] / "pmk_net" / "sim" / "assets"


def test_the_committed_yumi_urdf_is_what_the_generator_writes():
    assert (SIM_ASSETS / "yumi.urdf").read_text(encoding="utf-8") == urdf()


def test_the_committed_tag_files_are_what_the_generator_writes(tmp_path):
    written = write_tag_assets(tmp_path, TAG_IDS)
    assert len(written) == 3 * len(TAG_IDS)
    for new in written:
        old = ASSET_DIR / new.name
        if new.suffix == ".png":  # compare pixels: an encoder may order the bytes otherwise
            a, b = cv2.imread(str(old), cv2.IMREAD_UNCHANGED), cv2.imread(str(new), cv2.IMREAD_UNCHANGED)
            assert a is not None and a.shape == b.shape and np.array_equal(a, b), new.name
        else:
            assert old.read_text() == new.read_text(), new.name

"""Regenerate the README's screenshots (docs/screens/*.png) from the viewer check.

    python tools/readme_screens.py [--screens DIR]

Without ``--screens`` it runs the default coast and the KALPANA-1 study into a temporary
folder, checks both recordings in the headless viewer (``ops-replay viewer-check``: every tab
screenshot at 1600×900) and takes its pictures from there; with ``--screens DIR`` it takes
them from a check already made (e.g. CI's ``recordings/ci/screens``). Each chosen tab is
scaled to 960 px wide and stored with a 128-colour palette (≈ 100 KB each).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

from PIL import Image

ROOT = Path(__file__).resolve().parent.parent
OUT = ROOT / "docs" / "screens"
WIDTH_PX = 960

# (the recording's folder under the screens, the tab's file name prefix, the README's name)
PICKS = [
    ("pslv_c25_coast", "01-overview", "coast_overview.png"),
    ("pslv_c25_coast", "04-radar-ship-fiji", "coast_radar_ship_fiji_ekf.png"),
    ("kalpana1_launch_window", "01-profiles", "kalpana_profiles.png"),
]


def _check(tmp: Path) -> Path:
    from ops_replay.cli import main

    for args in (
        ["run", "--quiet", "--out", str(tmp)],
        ["run", str(ROOT / "scenarios/kalpana1_launch_window.toml"), "--quiet", "--out", str(tmp)],
    ):
        if main(args) != 0:
            sys.exit(f"readme_screens: ops-replay {' '.join(args)} failed")
    screens = tmp / "screens"
    rrds = [str(tmp / f"{folder}.rrd") for folder in dict.fromkeys(f for f, _, _ in PICKS)]
    if main(["viewer-check", *rrds, "--screens", str(screens), "--quiet"]) != 0:
        sys.exit("readme_screens: the viewer check failed (see above)")
    return screens


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--screens", type=Path, default=None, help="a viewer check's screens")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory(prefix="ops-replay-screens-") as tmp:
        screens = args.screens or _check(Path(tmp))
        OUT.mkdir(parents=True, exist_ok=True)
        for folder, prefix, name in PICKS:
            found = sorted((screens / folder).glob(f"{prefix}*.png"))
            if not found:
                sys.exit(f"readme_screens: no {folder}/{prefix}*.png under {screens}")
            with Image.open(found[0]) as im:
                h = round(im.height * WIDTH_PX / im.width)
                small = im.convert("RGB").resize((WIDTH_PX, h), Image.LANCZOS)
                small.quantize(colors=128).save(OUT / name, optimize=True)
            print(f"{OUT / name}: from {found[0]}")


if __name__ == "__main__":
    main()

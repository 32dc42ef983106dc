"""The printed summary of an orbit-tracking replay (issue #14)."""

from __future__ import annotations

import sys
from typing import Any, TextIO


def print_summary(summary: dict[str, Any], file: TextIO | None = None) -> None:
    file = sys.stdout if file is None else file
    m = summary["measurements"]
    print(f"{summary['scenario']}: {summary['satellite']} from {summary['tdm']}", file=file)
    print(f"measurements used: {m['total']} ({m['range']} ranges, {m['azel']} az/el pairs)",
          file=file)  # fmt: skip
    for r in summary["residuals"]:
        if r["station"] == "all":
            print(f"  {r['kind']:5s} post-update std {r['post_std']:.4g} {r['unit']}, pre-fit "
                  f"RMS {r['prefit_rms']:.4g} {r['unit']}", file=file)  # fmt: skip
    pf = summary["prefit_from"]

    def g(v, d):
        return "–" if v is None else f"{v:.{d}f}"

    print(f"pre-fit RMS from {pf['from_utc']}: range {g(pf['range_rms_m'], 1)} m, az "
          f"{g(pf['az_rms_deg'], 4)}°, el {g(pf['el_rms_deg'], 4)}°", file=file)  # fmt: skip
    for b in summary["biases"]:
        print(f"  {b['station']:10s} range bias {b['range_bias_m']:10.1f} ± "
              f"{b['range_bias_3sigma_m']:.1f} m (3σ)", file=file)  # fmt: skip
    b = summary["initial_epoch_state"]
    print(f"final state back at {b['epoch_utc']}: r = "
          f"{', '.join(f'{v:.1f}' for v in b['r_eme2000_m'])} m "
          f"(3σ {b['position_3sigma_m']:.0f} m)",
          file=file)  # fmt: skip
    ref = summary.get("reference")
    if ref:
        print(f"  {ref['initial_position_difference_m']:.0f} m from the reference solution",
              file=file)  # fmt: skip
    print(f"run time {summary['run_time_s']:.1f} s", file=file)

"""The Monte Carlo golden files of tests/golden/ (issue #15): ``montecarlo.json`` of N runs and
the per-step series behind the recording (NIS/NEES means, their bounds, RMS error and the
filter's own σ) as ``.npz``, from the code as it is.

    python tools/montecarlo_golden.py SCENARIO N OUT_STEM [--no-series]

tests/golden/montecarlo_n20.{json,npz} (the default scenario) and
montecarlo_separation_n20.json (the flight to separation: ``after_ignition``) were made with it
from the code before the Monte Carlo was batched (commit 7ed55b3, holding all runs at once);
tests/test_montecarlo_golden.py checks that the batched reductions reproduce them to 1e-12.
"""

import sys
from pathlib import Path

import numpy as np

from ops_replay.pipeline.montecarlo import run_montecarlo
from ops_replay.products.summary import summary_json
from ops_replay.scenario import load_scenario

scen, runs, out = sys.argv[1], int(sys.argv[2]), Path(sys.argv[3])
series = "--no-series" not in sys.argv[4:]
sc = load_scenario(scen)
p = run_montecarlo(sc, runs)
arrays = {}
for fc in p.consistency:
    base = f"{fc.station}/{fc.filter}"
    arrays[f"{base}/t_s"] = fc.t_s
    for k, c in fc.stats.items():
        arrays[f"{base}/{k}/mean"] = c.mean
        arrays[f"{base}/{k}/bounds"] = np.array([c.lower, c.upper])
    for k, v in fc.spread.items():
        arrays[f"{base}/spread/{k}"] = v
if series:
    np.savez_compressed(out.with_suffix(".npz"), **arrays)
out.with_suffix(".json").write_text(summary_json(p.summary))
print(f"wrote {out}.json" + (f" and {out}.npz ({len(arrays)} arrays)" if series else ""))

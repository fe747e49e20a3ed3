# SPDX-License-Identifier: MIT
"""swipenav-bench-sil: simulation speed of the lockstep SIL against the float
reference model on the Figure 5 gesture scenario, measured in the same run.

Value: simulated seconds per wall-clock second, each engine timed from the
compiled scenario files to the written trace (the SIL's time includes its
process start, about 4 ms here; the reference's excludes the Python
interpreter start). Each engine runs --repeat times; the best
(fastest) run counts, which is the usual way to suppress machine noise. Writes
a bench part (JSON list, see tools/bench_collect.py):
{name: "sil_speed_fig5", value, unit: "sim_s_per_wall_s", peer: "numpy_reference",
peer_value, ratio}.
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
import tempfile
from pathlib import Path
from typing import Sequence

from .engines import run_reference, run_sil
from .errors import SilError, SimInputError
from .params import DEFAULT_CONFIG_HEADER, DEFAULT_PLANT_FILE, REPO_ROOT, read_plant_file
from .scenario import compile_scenario, load_scenario

log = logging.getLogger("swipenav-bench-sil")

TARGET_REALTIME = 1000.0
TARGET_RATIO = 50.0


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="swipenav-bench-sil", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("-o", "--out", type=Path, required=True, help="bench part file to write (.part.json)")
    ap.add_argument("--scenario", type=Path, default=REPO_ROOT / "sim" / "scenarios" / "fig5_gesture.toml",
                    help="scenario to time (default: %(default)s)")
    ap.add_argument("--sil", type=Path, default=None,
                    help="SIL binary (default: $SWIPENAV_SIL, else build/sim/swipenav-sil)")
    ap.add_argument("--plant", type=Path, default=DEFAULT_PLANT_FILE, help="plant file (default: %(default)s)")
    ap.add_argument("--config-header", type=Path, default=DEFAULT_CONFIG_HEADER,
                    help="firmware configuration header for the reference model (default: %(default)s)")
    ap.add_argument("--repeat", type=int, default=5, help="runs per engine, best counts (default: %(default)s)")
    ap.add_argument("--trace-every", type=int, default=10, metavar="N",
                    help="trace row every N ticks, both engines (default: %(default)s)")
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(name)s: %(levelname)s: %(message)s")
    if args.repeat < 1:
        print(f"swipenav-bench-sil: --repeat {args.repeat}: expected an integer >= 1", file=sys.stderr)
        return 2
    try:
        sc = load_scenario(args.scenario, read_plant_file(args.plant))
        with tempfile.TemporaryDirectory(prefix="swipenav-bench-") as tmp:
            out = Path(tmp)
            compiled = compile_scenario(sc, out)
            sil_best = ref_best = None
            for _ in range(args.repeat):
                s = run_sil(compiled, out, plant_file=args.plant, sil=args.sil, trace_every=args.trace_every)
                r = run_reference(compiled, out, plant_file=args.plant, config_header=args.config_header,
                                  trace_every=args.trace_every)
                sil_speed, ref_speed = s.sim_s / s.wall_s, r.sim_s / r.wall_s
                sil_best = sil_speed if sil_best is None else max(sil_best, sil_speed)
                ref_best = ref_speed if ref_best is None else max(ref_best, ref_speed)
                log.info("SIL %.3f sim s in %.4f wall s; reference %.3f sim s in %.3f wall s",
                         s.sim_s, s.wall_s, r.sim_s, r.wall_s)
    except SimInputError as exc:
        print(f"swipenav-bench-sil: {exc}", file=sys.stderr)
        return 2
    except SilError as exc:
        print(f"swipenav-bench-sil: {exc}", file=sys.stderr)
        return 1
    assert sil_best is not None and ref_best is not None
    ratio = sil_best / ref_best
    part = [{"name": "sil_speed_fig5", "value": sil_best, "unit": "sim_s_per_wall_s",
             "peer": "numpy_reference", "peer_value": ref_best, "ratio": ratio}]
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(part, indent=2) + "\n")
    print(f"SIL {sil_best:.0f}x real time, reference {ref_best:.0f}x, ratio {ratio:.1f}x "
          f"(targets >= {TARGET_REALTIME:.0f}x and >= {TARGET_RATIO:.0f}x: "
          f"{'met' if sil_best >= TARGET_REALTIME and ratio >= TARGET_RATIO else 'NOT met'})")
    return 0


if __name__ == "__main__":
    sys.exit(main())

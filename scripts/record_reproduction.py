"""Add this machine's exact reproduction figures to shipped G1 policies' records.

Each record's ``reproduce`` block holds reference figures (the machine that shipped it) and, under
``machines``, the figures measured on each fingerprinted machine (``contactmimic.eval.reproduction``).
On a machine listed there the reproduction test is exact to the record's three decimals; elsewhere it
allows the rounding bound. This script measures ``REPRODUCE`` here and records it, but only where every
figure is within the rounding bound of the reference: a larger difference means the policy file or
the evaluation changed, and recording it would hide that. Refused, it names the figure and writes
nothing for that policy.

    .venv/bin/python scripts/record_reproduction.py            # every shipped G1 policy
    .venv/bin/python scripts/record_reproduction.py pick_up_box
"""

from __future__ import annotations

import argparse
import json
import sys

from ship_policy import reproduce_metrics

from contactmimic.atomic import write_json
from contactmimic.eval.reproduction import numeric_fingerprint, rounding_bound
from contactmimic.policies import SHIPPED_DIR, shipped_policies, shipped_record


def outside_bound(reference: dict, measured: dict) -> list[str]:
    """'condition/metric: measured vs reference' for each figure past its rounding bound."""
    bad = []
    for cond, row in reference.items():
        for key, value in row.items():
            got = measured.get(cond, {}).get(key)
            if got is None or abs(got - value) > rounding_bound(key) + 1e-9:
                bad.append(f"{cond}/{key}: {got} vs {value}")
    return bad


def main() -> int:
    g1 = sorted(n for n in shipped_policies() if shipped_record(n).get("task", "").startswith("motion-"))
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("names", nargs="*", help=f"shipped G1 policies (default: all): {g1}")
    args = parser.parse_args()
    unknown = sorted(set(args.names) - set(g1))
    if unknown:
        print(f"not a shipped G1 policy: {unknown}; shipped: {g1}", file=sys.stderr)
        return 2
    here, failed = numeric_fingerprint(), 0
    for name in args.names or g1:
        record = shipped_record(name)
        measured = reproduce_metrics(name)
        bad = outside_bound(record["reproduce"]["metrics"], measured)
        if bad:
            print(f"{name}: not recorded, outside the rounding bound: {'; '.join(bad)}", file=sys.stderr)
            failed += 1
            continue
        machines = [m for m in record["reproduce"].get("machines", []) if m["fingerprint"] != here]
        record["reproduce"]["machines"] = [*machines, {"fingerprint": here, "metrics": measured}]
        write_json(record, SHIPPED_DIR / f"{name}.json", indent=1)
        exact = measured == record["reproduce"]["metrics"]
        print(json.dumps({"policy": name, "recorded": True, "same_as_reference": exact}))
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())

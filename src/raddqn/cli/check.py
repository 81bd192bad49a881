"""The CI check: ``check`` (the quick grid's numbers against the committed references,
exactly on a known machine, else statistically; exit 1 on drift) and ``check-power`` (the
check's references and its power, trained afresh). Bad input is one line on stderr and exit
code 2.
"""

from __future__ import annotations

import os
import shlex
import sys
from pathlib import Path

from ..agent.fingerprint import describe, fingerprint_id, machine_fingerprint
from ..agent.fused import resolve_step
from ..files import atomic_write
from ..study.check import METRICS as CHECK_METRICS
from ..study.check import (
    check_exact,
    check_statistical,
    exact_entry,
    format_check,
    load_exact,
    load_statistical,
    summary_fingerprint,
    write_exact,
)
from ..study.paired import EXACT_COLUMNS, RUN_KEYS, judge, load_limits, paired_runs
from ..study.power import check_power
from .common import UsageError
from .reading import need_columns, read_csv

__all__ = ["cmd_check", "cmd_check_power", "ADD_A_MACHINE"]


def _summary_machine(runs) -> dict | None:
    """This machine's fingerprint, if it is the one the summary's runs were trained on."""
    fid = summary_fingerprint(runs)
    if fid is None:
        return None
    for step in ("fused", "reference"):
        for threads in range(1, (os.cpu_count() or 1) + 1):
            fp = machine_fingerprint(threads, step)
            if fingerprint_id(fp) == fid:
                return fp
    return None


def cmd_check(args) -> int:
    runs = read_csv(args.summary)
    need_columns(runs, args.summary, ["case", "exploration", "sync", "seed", "episodes", *CHECK_METRICS])
    fid = summary_fingerprint(runs)
    if args.write_exact:
        fp = _summary_machine(runs)
        if fp is None:
            raise UsageError(f"{args.summary}: its runs were not all trained on this machine "
                             f"(fingerprint {fid or 'mixed or unknown'}), so this machine cannot "
                             "write their exact reference")
        try:
            write_exact(args.write_exact, fid, exact_entry(runs, fp, "raddqn check " + " ".join(
                shlex.quote(a) for a in sys.argv[2:])))
        except ValueError as e:
            raise UsageError(str(e)) from None
        print(f"{args.write_exact}: the exact reference of machine {fid}")
        return 0
    paired = None
    try:
        exact = load_exact(args.exact)["machines"] if args.exact else {}
        entry = exact.get(fid) if fid else None
        mode = args.mode if args.mode != "auto" else ("exact" if entry else "statistical")
        if mode == "exact":
            if entry is None:
                raise UsageError(f"--mode exact: {args.exact}: no exact reference for the runs' "
                                 f"machine fingerprint {fid or '(mixed or unknown)'}")
            t, q, q_max = check_exact(runs, entry), None, None
            line = (f"mode: exact (machine fingerprint {fid} of {args.exact}: "
                    f"{describe(entry['fingerprint'])})")
        else:
            if not args.reference:
                raise UsageError("check: statistical mode needs --reference FILE")
            ref, z, q_max = load_statistical(args.reference)
            t, q = check_statistical(runs, ref, z, q_max)
            why = ("forced" if args.mode == "statistical" else
                   f"machine fingerprint {fid or '(mixed or unknown)'} has no exact reference"
                   + (f" in {args.exact}" if args.exact else ""))
            paired = _paired(args, why)
            line = (paired[0] if paired else
                    f"mode: statistical, unpaired ({why}; reference {args.reference}: "
                    f"{int(ref['n_ref'].iloc[0])} seeds, z = {z:.3f}, q_max = {q_max:.3f})")
    except ValueError as e:
        raise UsageError(str(e)) from None
    if paired:  # the paired test decides; the unpaired numbers follow for information
        text = "\n".join([line, "the paired test (it decides):", *paired[1]]) + "\n"
        text += format_check(t, "the unpaired numbers, for information:", q, q_max)
        ok = paired[2]
    else:
        text = format_check(t, line, q, q_max)
        ok = bool(t["pass"].all()) and (q is None or q <= q_max)
    text += ADD_A_MACHINE
    print(text, end="")
    if args.out and ok:
        atomic_write(Path(args.out), lambda p: Path(p).write_text(text))
    return 0 if ok else 1


#: what the check prints about exact references: how to add one's own and what it proves
ADD_A_MACHINE = (
    "exact references: a machine whose runs carry a fingerprint of config/reference/"
    "quick-exact.json is checked to the last bit; to add your own, run the quick grid once "
    "from a version you trust and then `raddqn check --summary results/quick/summary/runs.csv "
    "--write-exact config/reference/quick-exact.json`: later checks on that machine then catch "
    "any change against that earlier run of yours (a regression check), not whether that "
    "version reproduces the paper.\n")


def _paired(args, why: str):
    """The paired test (raddqn.study.paired) where its inputs are given and the random streams
    agree: (mode line, rule lines, pass); None to fall back on the unpaired numbers."""
    if not (args.episodes and args.paired):
        return None
    limits = load_limits(args.paired)
    ref_path = Path(args.paired).parent / limits.get("episodes_file", "quick-episodes.csv.gz")
    now, ref = read_csv(args.episodes), read_csv(ref_path)
    for path, df in ((args.episodes, now), (ref_path, ref)):
        need_columns(df, path, [*RUN_KEYS, "episode", *EXACT_COLUMNS, "epsilon", "mean_loss"])
    per_run = paired_runs(now, ref)
    if per_run.empty or not bool(per_run["streams"].all()):
        print(f"raddqn check: {int((~per_run['streams']).sum()) if len(per_run) else 'all'} "
              f"runs' first episode differs from the reference's ({ref_path}): the random "
              "streams differ (another torch?), so the runs cannot be paired; the unpaired "
              "numbers decide", file=sys.stderr)
        return None
    ok, lines = judge(per_run, limits)
    head = (f"mode: statistical, paired ({why}; each run against the reference's of the same "
            f"seed, episode by episode: {ref_path}, limits {args.paired}, set on "
            f"{limits.get('null_runs', '?')} runs that change the rounding only; false alarms "
            f"at most {limits.get('false_alarm_upper', float('nan')):.2%})")
    first = per_run.sort_values("diverge").head(5)
    lines.append("earliest divergences: " + ", ".join(
        f"{r.case}/{r.exploration}-{r.sync}/seed{r.seed} episode {r.diverge}"
        for r in first.itertuples()))
    return head, lines, ok


def cmd_check_power(args) -> int:
    try:
        s = check_power(args.work, args.out_dir, machine_fingerprint(1, resolve_step("auto")),
                        args.pool, args.grid)
    except (ValueError, RuntimeError) as e:
        raise UsageError(str(e)) from None
    print(f"{args.out_dir}: quick-exact.json (machine {s['fingerprint_id']}), quick.csv "
          f"(z {s['z']:.3f}, q_max {s['q_max']:.3f}), power.csv, power.md; false alarms "
          f"{s['false_alarms']} of {s['false_alarm_triples']} triples")
    return 0

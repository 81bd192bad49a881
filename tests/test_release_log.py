"""Algorithm 2 replayed over the release's own training log (raddqn replay-sync): our rules and
the release's win history give the release's 281 target updates exactly."""

from pathlib import Path

import pytest

from raddqn.agent import sync
from raddqn.agent.hyper import LOG_COLUMN, Hyper, RunSpec
from raddqn.agent.runner import train_runs
from raddqn.cli import main
from raddqn.study.release_log import (
    Episode,
    format_updates,
    read_log,
    read_log_syncs,
    replay_sync,
    same_update,
)

LOG = Path(__file__).parent / "data" / "release-log-seed3007-exp_v-S_improv.csv"


def test_the_release_log_replays_exactly_with_the_release_history():
    ref = read_log_syncs(LOG)
    got = replay_sync(read_log(LOG), Hyper())
    assert len(ref) == 281 and len(got) == 281
    assert sum(same_update(a, b) for a, b in zip(got, ref, strict=True)) == 281
    assert sum(e.outcome == "WL" for e in read_log(LOG)) == 51


def test_the_clean_history_differs_from_the_first_update():
    ref = read_log_syncs(LOG)
    got = replay_sync(read_log(LOG), Hyper(win_history="clean"))
    assert (ref[0].episode, ref[0].F, ref[0].unsynced) == (25, 576.0, 699)
    assert (got[0].episode, got[0].kind, got[0].F, got[0].unsynced) == (24, "fast", 575.0, 668)


def test_the_command_prints_the_updates(capsys):
    assert main(["replay-sync", str(LOG)]) == 0
    captured = capsys.readouterr()
    out = captured.out.splitlines()
    assert captured.err == f"{LOG}: agrees with 281 of the log's 281 target updates\n"
    assert out[0] == "episode,kind,F,unsynced" and out[1] == "25,fast,576.000000,699"
    assert len(out) == 282
    assert main(["replay-sync", str(LOG), "--set", "win_history=clean"]) == 0
    assert capsys.readouterr().out.splitlines()[1] == "24,fast,575.000000,668"
    assert main(["replay-sync", str(LOG), "--sync", "vanilla"]) == 0
    rows = capsys.readouterr().out.splitlines()[1:]
    assert rows and all(r.split(",")[1:] == ["regular", "600.000000", "600"] for r in rows)


@pytest.mark.parametrize("make, reason", [
    (lambda p: p.write_text("episode,moves\n0,31\n"), "missing columns outcome"),
    (lambda p: p.write_text("episode,outcome,moves\n0,X,31\n"), "line 2: unknown outcome 'X'"),
    (lambda p: p.write_text("episode,outcome,moves\n0,L,31\n2,L,31\n"),
     "line 3: episode 2 does not follow episode 0"),
    (lambda p: p.write_text(""), "the log is empty"),
    (lambda p: p.write_text("episode,outcome,moves\n"), "has no episodes"),
    (lambda p: p.write_text("episode,outcome,moves\n0,WL,12\n"), "WL (a win on the last move)"),
    (lambda p: p.write_text("episode,outcome,moves\n0,L,x\n"), "must be integers"),
    (lambda p: p.mkdir(), "is a directory"),
])
def test_bad_logs_are_one_line_and_exit_2(tmp_path, capsys, make, reason):
    p = tmp_path / "log.csv"
    make(p)
    assert main(["replay-sync", str(p)]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    assert captured.err.count("\n") == 1 and str(p) in captured.err and reason in captured.err


def test_replaying_a_trained_run_gives_its_own_updates():
    """The replay and the trainer run the same rules: a trained run's episodes, replayed,
    give the fast and slow updates its log counted, episode by episode."""
    h = Hyper(episodes=300)
    specs = [RunSpec("case1", "partial", "improvised", 7), RunSpec("case2", "vanilla",
                                                                   "improvised", 8)]
    total = 0
    for res in train_runs(specs, h):
        steps = res.logs[:, LOG_COLUMN["steps"]].astype(int)
        won = res.logs[:, LOG_COLUMN["win"]] > 0
        eps = [Episode(i, ("WL" if s == h.max_moves + 1 else "W") if w else "L", int(s))
               for i, (s, w) in enumerate(zip(steps, won, strict=True))]
        counts = {}
        for u in replay_sync(eps, h):
            counts[(u.episode, u.kind)] = counts.get((u.episode, u.kind), 0) + 1
        for kind in ("fast", "slow"):
            logged = res.logs[:, LOG_COLUMN[f"sync_{kind}"]].astype(int)
            assert [counts.get((i, kind), 0) for i in range(len(eps))] == logged.tolist()
        total += int(res.logs[:, [LOG_COLUMN["sync_fast"], LOG_COLUMN["sync_slow"]]].sum())
    assert total > 10
    assert format_updates([]) == "episode,kind,F,unsynced\n"


def _log(tmp_path, episodes, syncs):
    """A log in the release's format: episodes (outcome, moves), the release's updates."""
    lines = ["episode,outcome,moves,syncs"]
    lines += [f"{i},{o},{m},{syncs.get(i, '')}" for i, (o, m) in enumerate(episodes)]
    p = tmp_path / "log.csv"
    p.write_text("\n".join(lines) + "\n")
    return p


#: constructed logs where Algorithm 2's period is a whole number when an update fires: after
#: 24 entries with 7 wins F = 600 - 600 * 7/24 = 425 (600 * (1 - 7/24) = 424.99999999999994),
#: and with 10 wins F = 350 (slow period 700; the other order 699.99999999999986). The release
#: fires when the counter passes F: at 426 (fast), at 701 (slow).
WHOLE_PERIODS = {
    # 17 losses, then 7 short wins (each a new maximum of the running win fraction, the last 5
    # wins shorter than the older episodes): fast, with the counter at 410 before episode 24
    "fast": ([("L", 20)] * 17 + [("W", 10)] * 7 + [("L", 31)],
             {24: "fast:0.2917:425.0:426"}, "24,fast,425.000000,426", 425),
    # 7 wins first (the running win fraction reaches 1 and is never a new maximum again, so no
    # fast update), 14 losses, 3 wins: slow, with the counter at 690 before episode 24
    "slow": ([("W", 25)] * 7 + [("L", 31)] * 14 + [("W", 27)] * 3 + [("L", 31)],
             {24: "slow:0.4167:350.0:701"}, "24,slow,350.000000,701", 700),
}


@pytest.mark.parametrize("kind", list(WHOLE_PERIODS))
def test_a_whole_period_fires_with_the_releases_counter(tmp_path, capsys, monkeypatch, kind):
    episodes, syncs, row, early = WHOLE_PERIODS[kind]
    log = _log(tmp_path, episodes, syncs)
    assert main(["replay-sync", str(log)]) == 0
    out, err = capsys.readouterr()
    assert out.splitlines()[1:] == [row]
    assert err.strip() == f"{log}: agrees with 1 of the log's 1 target updates"
    # the other order of the same product fires a move early: the test can fail
    monkeypatch.setattr(sync, "period", lambda R, s: s * (1 - R))
    assert main(["replay-sync", str(log)]) == 0
    out, err = capsys.readouterr()
    assert out.splitlines()[1].split(",")[-1] == str(early)
    assert "agrees with 0 of the log's 1" in err and "first difference: update 1" in err

"""The recorder's check of what a recording misses, without a recorder: gaps in the step grid of
the every-step streams as they come, and fewer messages than the final reports say were sent."""

from __future__ import annotations

import numpy as np

from iwm_bag.completeness import RecordingCheck
from iwm_msgs_py.graph import CONTROLLER_REPORT, WHOLE_RUN_REPORT
from iwm_msgs_py.interfaces import applied_wire, state_wire

DT_NS = 1_000_000


def _state(k: int) -> bytes:
    return state_wire(("x",), source="/iwm_plant").encode(k * DT_NS, position=[0.0, 0.0], velocity=[0.0, 0.0])


def _batch(first: int, steps: int) -> bytes:
    wire = applied_wire(("c",), DT_NS, source="/iwm_plant")
    rows = np.zeros((steps, len(wire.names)))
    return wire.encode(first * DT_NS, position=rows, velocity=rows, effort=rows)


def test_gaps_in_the_step_grid_are_counted_and_said_once_a_gap() -> None:
    said: list[tuple[str, str]] = []
    check = RecordingCheck({"/iwm/state": 0, "/iwm/applied": 0}, lambda topic, line: said.append((topic, line)))
    check.watch("/iwm/state")
    check.watch("/iwm/applied")
    for k in (0, 1, 2, 5, 6):  # steps 3 and 4 never came
        check.check_grid("/iwm/state", _state(k), batched=False)
    for first in (0, 10, 30):  # the batch of steps 20-29 never came
        check.check_grid("/iwm/applied", _batch(first, 10), batched=True)
    assert check.lost == {"/iwm/state": 2, "/iwm/applied": 10}
    assert check.first_gap == {"/iwm/state": 0.003, "/iwm/applied": 0.02}
    assert [topic for topic, _ in said] == ["/iwm/state", "/iwm/applied"]
    assert "2 steps of /iwm/state missing from t = 0.003 s" in said[0][1]
    missing = check.missing(final=False)
    assert missing["/iwm/state"].startswith("2 steps missing") and set(missing) == {"/iwm/state", "/iwm/applied"}


def test_fewer_received_than_the_final_reports_say_is_missing() -> None:
    counts = {"/iwm/state": 1000, "/iwm/damper_command": 998}
    check = RecordingCheck(counts, lambda topic, line: None)
    assert check.missing() == {} and check.plant_finished() is None
    final = {"published /iwm/state": "1000", "final": "True", "finished": "True"}
    check.note_report(f"/iwm_plant{WHOLE_RUN_REPORT}", final)
    check.note_report(f"/iwm_controller{CONTROLLER_REPORT}", {"published /iwm/damper_command": "1000"})
    assert check.missing() == {"/iwm/damper_command": "998 of 1000 published"}
    assert check.missing(final=False) == {}  # in flight until the end
    assert check.plant_finished() is True
    record = check.record()
    assert record["complete"] == "False" and record["missing /iwm/damper_command"] == "998 of 1000 published"
    counts["/iwm/damper_command"] = 1000
    assert check.missing() == {} and check.record()["complete"] == "True"

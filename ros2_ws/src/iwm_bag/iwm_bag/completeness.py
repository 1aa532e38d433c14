"""What a recording misses, as the recorder checks it: gaps in the plant's step grid as the
messages of its every-step streams arrive (state: one a step; outputs, applied: batches of
consecutive steps), and, at the end, fewer messages received than the plant's and the
controller's last reports say they published. No rclpy: the checks are the numbers; the
recorder feeds them and says what they find."""

from __future__ import annotations

from collections.abc import Callable, Mapping

from iwm_msgs_py.cdr import stamp_ns
from iwm_msgs_py.graph import CONTROLLER_REPORT, WHOLE_RUN_REPORT, final_report_finished
from iwm_msgs_py.wire import batch_span

__all__ = ["RecordingCheck"]


class RecordingCheck:
    """The counts of one recording and what they say is missing.

    Parameters
    ----------
    counts : dict of str to int
        Messages received and written, by topic (the recorder's; filled as it writes).
    warn_gap : callable
        Called with a stream's topic and a line to say when steps of it are missing.
    """

    def __init__(self, counts: dict[str, int], warn_gap: Callable[[str, str], None]) -> None:
        self.counts = counts
        self.lost: dict[str, int] = {}  # steps missing in the grid of the 1 kHz streams, as they arrive
        self.first_gap: dict[str, float] = {}  # s of sim time: where each stream's first gap began
        self.reports: dict[str, dict[str, str]] = {}  # the last status per name, of this namespace's nodes
        self.final_seen = False  # the plant's final report arrived: the run is over, its end to be confirmed
        self.dt_ns = 1_000_000  # the plant's step, from its configuration once it arrives
        self._next_stamp: dict[str, int] = {}  # per grid stream: the step the next message should begin at (ns)
        self._warn_gap = warn_gap

    def watch(self, topic: str) -> None:
        """Count the gaps of ``topic`` (a stream with a message every step, or batches of them).

        Parameters
        ----------
        topic : str
            The topic's name as subscribed.
        """
        self.lost[topic] = 0

    def check_grid(self, topic: str, data: bytes, batched: bool) -> None:
        """Steps missing between two messages of a stream of every step: counted, said at once.

        Parameters
        ----------
        topic : str
            The stream (``watch``-ed).
        data : bytes
            The message's CDR.
        batched : bool
            A JointTrajectory of consecutive steps (else one message a step).
        """
        span = batch_span(data) if batched else (stamp_ns(data), 1)
        if span is None:
            return  # not a batch: the readers count it unreadable
        stamp, steps = span
        expected = self._next_stamp.get(topic)
        self._next_stamp[topic] = max(stamp + steps * self.dt_ns, expected or 0)
        if expected is not None and stamp > expected:
            gap = (stamp - expected) // self.dt_ns
            self.lost[topic] += gap
            self.first_gap.setdefault(topic, expected * 1e-9)
            self._warn_gap(topic, f"{gap} steps of {topic} missing from t = {expected * 1e-9:.3f} s "
                                  f"({self.lost[topic]} in all): a publisher's history was overrun, the recorder "
                                  "fell behind it")

    def note_report(self, name: str, values: Mapping[str, str]) -> None:
        """A node's latest status (its published counts are compared at the end).

        Parameters
        ----------
        name : str
            The status's name.
        values : mapping of str to str
            Its entries.
        """
        self.reports[name] = dict(values)
        if name.endswith(WHOLE_RUN_REPORT) and values.get("final") == "True":
            self.final_seen = True

    def missing(self, final: bool = True) -> dict[str, str]:
        """Per topic, what did not reach the bag: gaps in the step grid as they came, and (``final``:
        once nothing is in flight any more) fewer received than the plant's and the
        controller's last reports say they published.

        Parameters
        ----------
        final : bool, optional
            Compare with the final reports' counts too.

        Returns
        -------
        dict of str to str
            Per topic, what is missing, a phrase (empty: nothing).
        """
        found: dict[str, str] = {}
        for topic, n in self.lost.items():
            if n:
                found[topic] = f"{n} steps missing (the first at t = {self.first_gap[topic]:.3f} s)"
        for name, values in self.reports.items() if final else ():
            if not (name.endswith(WHOLE_RUN_REPORT) or name.endswith(CONTROLLER_REPORT)):
                continue
            for key, value in values.items():
                topic = key.removeprefix("published ")
                if key.startswith("published ") and topic in self.counts and value.isdigit():
                    short = int(value) - self.counts[topic]
                    if short > 0:
                        found[topic] = (f"{found[topic]}; " if topic in found else "") + \
                            f"{self.counts[topic]} of {value} published"
        return found

    def plant_finished(self) -> bool | None:
        """The plant's last report says it finished (None: no final report received)."""
        return final_report_finished(next((v for k, v in self.reports.items() if k.endswith(WHOLE_RUN_REPORT)),
                                          None))

    def record(self) -> dict[str, str]:
        """The ``recording`` metadata record the bag ends with: what was received, what is
        missing, whether the plant finished and the recording is complete.

        Returns
        -------
        dict of str to str
            The record's entries.
        """
        missing = self.missing()
        finished = self.plant_finished()
        return {**{f"received {t}": str(n) for t, n in self.counts.items()},
                **{f"steps missing {t}": str(n) for t, n in self.lost.items()},
                **{f"missing {t}": why for t, why in missing.items()},
                "plant finished": str(finished), "complete": str(not missing and finished is True)}

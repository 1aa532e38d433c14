"""``replay``: publish a recorded bag's topics again, with their recorded timing and QoS.

    replay BAG [--topics T [T ...]] [--exclude T [T ...]] [--rate R] [--start-offset S]
               [--playback-duration S] [--loop] [--start-paused] [--answers TOPIC] [--no-clock]
               [--wait-subscribers N] [--ros-args ...]

Each chosen topic is published as the raw CDR recorded (no deserialisation), with the QoS
its publishers offered when it was recorded (a latched topic, the road preview, is latched
again); message i goes out (log_i - log_0) / R after the first (R = 1: as recorded; R = 0:
no delay). ``--answers TOPIC`` paces the replay by a node that answers it, as the plant's
lockstep does: each stamped message waits for the message on TOPIC that carries its
header stamp (a controller's command answering a state), so a rerun loses nothing and
goes as fast as the subscriber takes them. Without it a subscriber with a shallow queue
(the controller keeps 4 states) can drop samples of a burst: a lockstep run's recorded
timing (about 2 kHz) measured 69 of 3000 states dropped that way. /clock is replayed with
the chosen topics whenever the bag holds it, so nodes on ``use_sim_time`` follow the
recorded sim time (``--no-clock`` leaves it out, whatever else is chosen).

As ``ros2 bag play`` does: ``--start-offset`` skips the bag's first seconds, ``--playback-duration``
plays that many seconds of it, ``--loop`` plays it again until stopped, ``--exclude`` leaves
topics out, and the node offers rosbag2's player services (``std_srvs/Trigger``, as no
rosbag2_interfaces wheel exists here): ``~/pause``, ``~/resume``, ``~/toggle_paused``,
``~/play_next`` (one message while paused) and ``~/is_paused`` (success = paused); a pause
stops the replay's clock, so resuming keeps the recorded spacing. ``--start-paused`` waits for
``~/resume`` (or steps) before the first message.

The use case it is built for: rerun a controller, with the same or another law and gains,
against the states a run recorded, and record its commands::

    recorder --ros-args -p output:=bags/rerun
    controller_node --ros-args -p c_sky1:=1500.0
    replay bags/run --topics /iwm/state --answers /iwm/damper_command --rate 0 --wait-subscribers 2

Exit status: 0 done (or Ctrl-C), 2 a bad argument or bag, 4 subscribers not there in time
or an answer that did not come (after one re-offer).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from rclpy.duration import Duration
from rclpy.executors import Executor
from rclpy.node import Node
from rclpy.publisher import Publisher
from rclpy.qos import DurabilityPolicy, HistoryPolicy, LivelinessPolicy, QoSProfile, ReliabilityPolicy
from rosbags.rosbag2.metadata import parse_qos
from std_srvs.srv import Trigger

from iwm_bag.qos import ReplayQos, replay_qos_of
from iwm_bag.read import bag_channels, iter_messages
from iwm_core.cli.common import CommandParser
from iwm_core.errors import ConfigError
from iwm_msgs_py.cdr import stamp_ns
from iwm_msgs_py.graph import ALL_TOPICS, TOPIC_CLOCK, TOPIC_PARAMETER_EVENTS
from iwm_msgs_py.interfaces import RECORD_DEPTH, message_class
from iwm_runtime.spin import StopRequest, run_node

from .live_view import LiveView

__all__ = ["ReplayNode", "build_parser", "main"]

DEFAULT_QOS = QoSProfile(depth=100)  # reliable, volatile: for a bag that recorded no QoS
# answers: deep, volatile (a latched history of the answering node's earlier commands is no answer)
ANSWER_QOS = QoSProfile(depth=RECORD_DEPTH)
SKIPPED = (TOPIC_PARAMETER_EVENTS,)  # every node publishes its own; replayed ones would be false
ANSWER_TIMEOUT = 1.0  # s: an answer not in after this is asked for again, once
MIN_RATE = 1e-3  # a slower replay of a 60 s bag would take 17 hours


def replay_qos(recorded: ReplayQos | None, default: QoSProfile) -> QoSProfile:
    """The rclpy profile of a recorded one (``iwm_bag.qos``), ``default`` for none."""
    if recorded is None:
        return default
    return QoSProfile(history=HistoryPolicy.KEEP_ALL if recorded.keep_all else HistoryPolicy.KEEP_LAST,
                      depth=recorded.depth,
                      reliability=ReliabilityPolicy.RELIABLE if recorded.reliable else ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL if recorded.latched else DurabilityPolicy.VOLATILE,
                      deadline=Duration(nanoseconds=recorded.deadline_ns),
                      lifespan=Duration(nanoseconds=recorded.lifespan_ns), liveliness=LivelinessPolicy.AUTOMATIC,
                      liveliness_lease_duration=Duration(nanoseconds=recorded.lease_ns))



class ReplayError(ConfigError):
    pass


def build_parser() -> argparse.ArgumentParser:
    p = CommandParser(prog="replay", description=__doc__.splitlines()[0],
                                epilog="ROS arguments (remapping, namespace) go after --ros-args.")
    p.add_argument("bag", type=Path, help="a bag folder (rosbag2 layout) or an .mcap file")
    p.add_argument("--topics", nargs="+", metavar="T", default=None,
                   help="topics to publish, as recorded (default: all but /parameter_events)")
    p.add_argument("--exclude", nargs="+", metavar="T", default=[],
                   help="topics to leave out, as recorded (of --topics, or of all)")
    p.add_argument("--rate", type=float, default=1.0, metavar="R",
                   help="speed factor on the recorded timing; 0: as fast as the subscribers take them (default 1)")
    p.add_argument("--start-offset", type=float, default=0.0, metavar="S",
                   help="skip the bag's first S s (of its recorded time; default 0)")
    p.add_argument("--playback-duration", type=float, default=0.0, metavar="S",
                   help="play S s of the bag from the offset (0: to its end; default 0)")
    p.add_argument("--loop", action="store_true", help="play the bag again from the offset until stopped (Ctrl-C)")
    p.add_argument("--start-paused", action="store_true",
                   help="wait for ~/resume (or ~/play_next) before the first message")
    p.add_argument("--answers", default=None, metavar="TOPIC",
                   help="wait, after each stamped message, for the message on TOPIC with the same header stamp "
                        "(e.g. /iwm/damper_command: a controller's answer to each state)")
    p.add_argument("--no-clock", action="store_true", help="do not replay /clock with the chosen topics")
    p.add_argument("--wait-subscribers", type=int, default=0, metavar="N",
                   help="before the first message, wait until every chosen topic but /clock has N subscribers")
    p.add_argument("--wait-timeout", type=float, default=30.0, metavar="S",
                   help="give up (status 4) after S s of waiting for subscribers (default 30)")
    p.add_argument("--foxglove", type=int, default=0, metavar="PORT",
                   help="also serve the replay to Foxglove on ws://localhost:PORT (the recorder's live view), "
                        "starting when a Foxglove client has subscribed (within --wait-timeout)")
    p.add_argument("--settle", type=float, default=0.5, metavar="S",
                   help="wait S s after the subscribers matched, so that their own writers match their readers "
                        "(DDS discovery is asymmetric; default 0.5)")
    return p


def parse_options(argv: list[str]) -> argparse.Namespace:
    own = argv[1:argv.index("--ros-args")] if "--ros-args" in argv else argv[1:]
    args = build_parser().parse_args(own)
    if not (args.rate == 0 or MIN_RATE <= args.rate <= 1000):
        raise ReplayError(f"--rate {args.rate:g}: must be 0 (no delay) or in [{MIN_RATE:g}, 1000]")
    if not 0 <= args.foxglove <= 65535:
        raise ReplayError(f"--foxglove {args.foxglove}: must be a port in [1, 65535] (0: none)")
    if not 0 <= args.wait_subscribers <= 100:
        raise ReplayError(f"--wait-subscribers {args.wait_subscribers}: must be in [0, 100]")
    if not 0 < args.wait_timeout <= 3600 or not 0 <= args.settle <= 60:
        raise ReplayError("--wait-timeout must be in (0, 3600] s and --settle in [0, 60] s")
    for name in ("start_offset", "playback_duration"):
        value = getattr(args, name)
        if not (value == value and 0 <= value <= 1e6):  # NaN fails the first
            raise ReplayError(f"--{name.replace('_', '-')} {value:g}: must be in [0, 1e6] s")
    if args.loop and args.answers:
        raise ReplayError("--loop with --answers: a rerun answers each state once; loop without --answers")
    return args


class ReplayNode(Node):
    """Replay: a bag's recorded topics published again at their recorded pace, ``rate`` times
    faster (0: as fast as the subscribers take them, paced by ``--answers``)."""

    def __init__(self, options: argparse.Namespace, **kwargs: object) -> None:
        super().__init__("iwm_replay", **kwargs)  # type: ignore[arg-type]
        self.options = options
        channels = bag_channels(options.bag)
        wanted = list(options.topics) if options.topics else [t for t in channels if t not in SKIPPED]
        missing = [t for t in [*wanted, *options.exclude] if t not in channels]
        if missing:
            raise ReplayError(f"bag {options.bag}: no topic {', '.join(missing)}; it holds "
                              f"{', '.join(sorted(channels))}")
        # each graph's sim time is its namespace's clock: the clocks of the replayed topics' graphs
        clocks = {f"{t.rsplit('/iwm/', 1)[0]}/{TOPIC_CLOCK}" for t in wanted if "/iwm/" in t}
        clocks = {c if c.startswith("/") else f"/{c}" for c in clocks}
        if not options.no_clock:
            wanted += sorted(c for c in clocks if c in channels and c not in wanted)
        else:  # no clock at all, even one the bag's "all topics" would bring
            wanted = [t for t in wanted if t.rsplit("/", 1)[-1] != TOPIC_CLOCK]
        wanted = [t for t in wanted if t not in options.exclude]
        if not wanted:
            raise ReplayError(f"bag {options.bag}: nothing left to replay (--topics {options.topics}, --exclude "
                              f"{options.exclude}, --no-clock {options.no_clock})")
        self.clock_topics = {t for t in wanted if t.rsplit("/", 1)[-1] == TOPIC_CLOCK}
        self.publishers_by_topic: dict[str, Publisher] = {}
        for topic in wanted:
            msgtype, qos_text = channels[topic]
            try:
                cls = message_class(msgtype)
            except (ImportError, AttributeError, ValueError):
                raise ReplayError(f"bag {options.bag}: topic {topic} has type {msgtype!r}, "
                                  "not installed here") from None
            try:
                qos = replay_qos(replay_qos_of(parse_qos(qos_text)), DEFAULT_QOS) if qos_text else DEFAULT_QOS
            except Exception:
                qos = DEFAULT_QOS
            # a deep history: replayed faster than recorded, a burst must not drop samples
            qos.depth = max(qos.depth, RECORD_DEPTH) if topic not in self.clock_topics else qos.depth
            self.publishers_by_topic[topic] = self.create_publisher(cls, topic, qos)
        self.published = dict.fromkeys(self.publishers_by_topic, 0)
        self.answered: set[int] = set()  # header stamps (ns) answered on --answers
        self.answers = 0
        if options.answers:
            msgtype = channels.get(options.answers, (ALL_TOPICS.get(options.answers.lstrip("/"), ""), ""))[0] \
                or "sensor_msgs/msg/JointState"
            self.create_subscription(message_class(msgtype), options.answers, self._on_answer, ANSWER_QOS, raw=True)
        self.failed: str | None = None
        self.paused = bool(options.start_paused)
        self._steps = 0  # ~/play_next requests not yet played
        self.passes = 0  # times the bag was played (--loop: more than once)
        self._bag_start: int | None = None
        for name, handler in (("pause", self._pause), ("resume", self._resume), ("toggle_paused", self._toggle),
                              ("play_next", self._play_next), ("is_paused", self._is_paused)):
            self.create_service(Trigger, f"~/{name}", handler)
        self.live = LiveView(options.foxglove, name=f"iwm replay {options.bag.name}") if options.foxglove else None
        if self.live is not None:
            self.get_logger().info(f"live view for Foxglove on ws://localhost:{self.live.port}: the replay starts when "
                                   "a client has subscribed")
        self.get_logger().info(f"replaying {', '.join(self.publishers_by_topic)} from {options.bag} at rate "
                               f"{options.rate:g}")

    # -- rosbag2's player services (std_srvs/Trigger) ------------------------------------
    def _pause(self, _request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        self.paused, response.success, response.message = True, True, "paused"
        return response

    def _resume(self, _request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        self.paused, response.success, response.message = False, True, "playing"
        return response

    def _toggle(self, _request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        self.paused = not self.paused
        response.success, response.message = True, "paused" if self.paused else "playing"
        return response

    def _play_next(self, _request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        # rosbag2 plays the next message only while paused
        if not self.paused:
            response.success, response.message = False, "not paused: ~/play_next steps a paused replay"
            return response
        self._steps += 1
        response.success, response.message = True, "the next message goes out"
        return response

    def _is_paused(self, _request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        response.success, response.message = self.paused, "paused" if self.paused else "playing"
        return response

    def _hold(self, executor: Executor, stop: StopRequest) -> int:
        """While paused (and no step asked for): serve the services. Returns the ns spent paused."""
        began = time.monotonic_ns()
        while self.paused and not self._steps and not stop():
            executor.spin_once(timeout_sec=0.02)
        if self.paused and self._steps:
            self._steps -= 1
        return time.monotonic_ns() - began

    def _on_answer(self, data: bytes) -> None:
        self.answered.add(stamp_ns(data))
        self.answers += 1

    def _await_answer(self, executor: Executor, publisher: Publisher, data: bytes, stamp: int) -> bool:
        for attempt in range(2):
            deadline = time.monotonic() + ANSWER_TIMEOUT
            while stamp not in self.answered:
                if time.monotonic() > deadline:
                    break
                executor.spin_once(timeout_sec=0.001)
            else:
                self.answered.discard(stamp)
                return True
            if attempt == 0:
                publisher.publish(data)  # lost on the way, or the answering node restarted: once more
        self.failed = (f"no answer on {self.options.answers} to the message stamped {stamp * 1e-9:.3f} s within "
                       f"{2 * ANSWER_TIMEOUT:g} s")
        return False

    def wait_for_subscribers(self, executor: Executor) -> bool:
        """Wait (``--wait-timeout``) for the subscribers ``--wait-for`` names, or a Foxglove client; False
        when they did not come (``failed`` says why).

        Parameters
        ----------
        executor : Executor
            The executor the player is in.

        Returns
        -------
        bool
            They came.
        """
        deadline = time.monotonic() + self.options.wait_timeout
        if self.live is not None:
            if not self.live.subscribed.wait(timeout=self.options.wait_timeout):
                self.failed = f"no Foxglove client subscribed within {self.options.wait_timeout:g} s"
                return False
            time.sleep(self.options.settle)  # the client's other channels: subscribed a moment later
        n = self.options.wait_subscribers
        if n <= 0:
            return True
        matched_at = None
        while time.monotonic() < deadline:
            short = [t for t, p in self.publishers_by_topic.items()
                     if t not in self.clock_topics and p.get_subscription_count() < n]
            if not short:
                matched_at = matched_at or time.monotonic()
                if time.monotonic() - matched_at >= self.options.settle:
                    return True
            else:
                matched_at = None
            executor.spin_once(timeout_sec=0.02)
        self.failed = (f"no {n} subscriber(s) within {self.options.wait_timeout:g} s on "
                       + ", ".join(f"{t} ({p.get_subscription_count()})" for t, p in self.publishers_by_topic.items()
                                   if t not in self.clock_topics and p.get_subscription_count() < n))
        return False

    def replay(self, executor: Executor, stop: StopRequest) -> None:
        """Play the bag (from ``--start-offset``, for ``--playback-duration``; again with ``--loop``).

        Parameters
        ----------
        executor : Executor
            The executor the player is in (its services answer between messages).
        stop : StopRequest
            Ends the replay when set.
        """
        while not stop() and not self.failed:
            self.passes += 1
            if not self._play_once(executor, stop) or not self.options.loop:
                break
        for publisher in self.publishers_by_topic.values():
            publisher.wait_for_all_acked(Duration(seconds=2.0))
        if self.live is not None:
            self.live.close()

    def _earliest_log(self) -> int:
        """The bag's earliest log time (ns) of any message (cached after the first pass)."""
        if self._bag_start is None:
            times = [item[2].log_time for item in iter_messages(self.options.bag) if isinstance(item, tuple)]
            self._bag_start = min(times) if times else 0
        return self._bag_start

    def _play_once(self, executor: Executor, stop: StopRequest) -> bool:
        """One pass over the bag's window; False when it ended early (damaged, no answer) or was stopped."""
        rate = self.options.rate
        offset_ns, length_ns = int(self.options.start_offset * 1e9), int(self.options.playback_duration * 1e9)
        # the window counts from the bag's earliest log time (any topic); the file holds each topic's
        # messages in the order they were taken, not in one order of log time, so it is looked up
        bag_start = self._earliest_log() if offset_ns or length_ns else None
        first_log: int | None = None  # the window's first message
        start = time.monotonic_ns()
        for n, item in enumerate(iter_messages(self.options.bag)):
            if isinstance(item, str):
                self.get_logger().warning(f"the bag ends early ({item}): replayed up to there")
                return False
            if not isinstance(item, tuple):
                continue
            if stop():
                return False
            topic, msgtype, record = item
            if bag_start is not None and not (offset_ns <= record.log_time - bag_start < (
                    offset_ns + length_ns if length_ns else 1 << 62)):
                continue
            publisher = self.publishers_by_topic.get(topic)
            if publisher is None:
                continue
            first_log = record.log_time if first_log is None else first_log
            start += self._hold(executor, stop)  # a pause stops the replay's clock
            if rate > 0 and not self.paused:
                due = start + int((record.log_time - first_log) / rate)
                while (wait := due - time.monotonic_ns()) > 0 and not stop():
                    executor.spin_once(timeout_sec=min(wait * 1e-9, 0.05))  # services, and Ctrl-C within 50 ms
                    if self.paused:
                        start += self._hold(executor, stop)
                        due = start + int((record.log_time - first_log) / rate)
            publisher.publish(record.data)
            self.published[topic] += 1
            if self.live is not None:
                self.live.offer(topic, record.data, msgtype)
            if self.options.answers and topic not in self.clock_topics:
                if not self._await_answer(executor, publisher, record.data, stamp_ns(record.data)):
                    return False
            elif n % 256 == 0:
                executor.spin_once(timeout_sec=0.0)
        return not stop()

    def summary(self) -> str:
        """What went out, by the names it went out under (a remapped topic: recorded -> published)."""
        def name(topic: str) -> str:
            actual = self.publishers_by_topic[topic].topic_name
            return topic if actual == topic else f"{topic} -> {actual}"

        loops = f" ({self.passes} passes)" if self.passes > 1 else ""
        return "replay: published " + ", ".join(f"{name(t)} {n}" for t, n in self.published.items()) + loops + (
            f"; {self.answers} answers on {self.options.answers}" if self.options.answers else "")



def _loop(executor: Executor, node: Node, stop: StopRequest) -> None:
    assert isinstance(node, ReplayNode)
    if node.wait_for_subscribers(executor):
        node.replay(executor, stop)


def _exit(node: Node, _stop: StopRequest) -> int:
    assert isinstance(node, ReplayNode)
    print(node.summary(), file=sys.stderr, flush=True)
    if node.failed:
        print(f"replay: error: {node.failed}", file=sys.stderr, flush=True)
        return 4
    return 0


def main(args: list[str] | None = None) -> None:
    """The replay's process: ``ros2 run iwm_bag replay BAG``.

    Parameters
    ----------
    args : list of str, optional
        The arguments (default: ``sys.argv``), ``--ros-args`` and what follows included.
    """
    argv = list(sys.argv if args is None else args)
    try:
        options = parse_options(argv)
    except ConfigError as exc:
        print(f"replay: error: {exc}", file=sys.stderr)
        sys.exit(2)
    run_node(lambda: ReplayNode(options), "replay", argv, loop=_loop, on_exit=_exit, config_errors=(ConfigError,))

"""Driver latency, CPU and endurance at 1 kHz telemetry, across designs and executors.

Three processes, as ``osor up`` runs them: the simulated hand (A) timestamps every telemetry frame
just before and just after its write; the driver (B, this process) runs alone on the executor under
test, SCHED_FIFO at osor up's default priority unless stated, and timestamps every JointState
publish and every setpoint frame it writes; a user process (C) subscribes to every OSOR topic, runs
the gesture node (or the driver's process does, a row that shows why ``osor up`` gives the driver a
process of its own) and calls a gesture service every 0.5 s, timestamping each call. CLOCK_MONOTONIC
is system wide, so the joins (on device time, and call -> next setpoint write) are exact.

Measured per configuration: telemetry frame written -> JointState publish() returned (p50, p99,
p99.9, for every JointState published: 200 Hz by default, every frame at 1 kHz), gesture service
call -> first setpoint frame on the wire that changes a channel, the driver process's CPU (all its
threads, and the read thread alone), how often the read thread was preempted, frames lost, and the
CPU time the hypervisor took from this virtual machine (steal, /proc/stat), which sets the tail here,
and a speed reference: the driver's hot work (a 5-frame hinge-filter batch) timed alone before the row.
Configurations: the reader thread publishes (the design) on the experimental Events,
SingleThreaded and MultiThreaded executor; the design at normal priority; the reader thread hands
samples to the executor, which publishes from a 1 kHz timer (the alternative); the design with
JointState at 1 kHz; the design with the DDS event thread left to preempt the read thread
(osor_driver.realtime's measure undone); with a lighter user process; with the user subscribing best effort
(REP 2003's advice for sensor data); holding one gesture (a single call, then no command
stream: the CPU of a hand at rest), also with best-effort subscribers; with the
MCAP recorder or the gesture node in the driver's process; with the driver on a core of its own
(the simulated hand and the user process on the other, as ``taskset`` would place them),
real-time and not; under a competing load (two busy processes, one per core), real-time and not.
Then a soak of the design. Real-time scheduling must be permitted (root or CAP_SYS_NICE).

    .venv/bin/python bench/bench_driver.py [--seconds 20] [--soak-seconds 600]
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import os
import resource
import subprocess
import sys
import tempfile
import threading
import time
from collections import deque
from dataclasses import dataclass
from pathlib import Path

import numpy as np

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
# Children inherit the parent's domain (they re-import this module, so it must not be re-drawn there).
os.environ.setdefault("ROS_DOMAIN_ID", str(60 + os.getpid() % 30))

DRIVER_CPUS = {0}  # with own_core: the driver's core; the other processes get the rest
LOAD = "import time\nend = time.monotonic() + {seconds}\nwhile time.monotonic() < end: pass"


# ---- process A: the simulated hand, timestamping what it writes ------------------------------------


def _process_cpu_s() -> float:
    usage = resource.getrusage(resource.RUSAGE_SELF)
    return usage.ru_utime + usage.ru_stime


def simulator(link: str, record: str, stop: mp.Event) -> None:
    from osor_sim.firmware import build_firmware
    from osor_sim.pty_server import PtyServer
    from osor_sim.settings import load_sim_settings

    class TimestampingServer(PtyServer):
        def __init__(self, *args: object) -> None:
            super().__init__(*args)
            self.sent: dict[int, tuple[float, float]] = {}

        def _send(self, data: bytes, now_s: float, *, tick: bool = True) -> None:
            # The bytes arrive during the write. Timed before it, a delay of this process before
            # it writes counts as the driver's; timed after it, a real-time driver on this core
            # may already have published. Both are kept: the truth lies between.
            before = time.monotonic()
            super()._send(data, now_s, tick=tick)
            after = time.monotonic()
            key = round(now_s * 1e6)
            if tick and data and key not in self.sent:  # a tick's frames, first for their device time
                self.sent[key] = (before, after)

    server = TimestampingServer(build_firmware(load_sim_settings()), Path(link))
    stopper = threading.Event()
    threading.Thread(target=lambda: (stop.wait(), stopper.set()), daemon=True).start()
    started_s, cpu0 = time.monotonic(), _process_cpu_s()
    server.run(stopper)
    keys = np.fromiter(server.sent.keys(), np.int64)
    cpu = (_process_cpu_s() - cpu0) / (time.monotonic() - started_s)
    sent_s = np.array(list(server.sent.values())).reshape(-1, 2)
    times = {"sent_s": sent_s[:, 0], "returned_s": sent_s[:, 1]}
    np.savez(record, device_time_us=keys, **times, overruns=server.overruns, cpu=cpu)
    server.close()


# ---- process C: a user of the graph ----------------------------------------------------------------


def user(record: str, stop: mp.Event, configuration: Configuration) -> None:
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from std_srvs.srv import Trigger

    from osor_gestures.library import load_gesture_library
    from osor_gestures.node import GestureNode
    from osor_msgs_py.names import DEFAULT_NAMESPACE, SENSOR_TOPICS, TOPIC_TYPES, gesture_service
    from osor_msgs_py.qos import SENSOR_CONSUMER_QOS
    from osor_record.node import message_class

    rclpy.init()
    node = rclpy.create_node("bench_user", namespace=DEFAULT_NAMESPACE)
    received = {topic: 0 for topic in TOPIC_TYPES}
    for topic, type_name in TOPIC_TYPES.items():
        qos = SENSOR_CONSUMER_QOS if configuration.user_sensor_qos and topic in SENSOR_TOPICS else 100
        node.create_subscription(
            message_class(type_name), topic, lambda _m, t=topic: received.__setitem__(t, received[t] + 1), qos, raw=True
        )
    # Two gestures that differ in every finger, so each accepted call changes the command (a call
    # that changes nothing puts nothing on the wire, and would time the next call instead).
    clients = [node.create_client(Trigger, gesture_service(name)) for name in ("number_5", "number_0")]
    if configuration.user_executor == "events":
        from rclpy.experimental import EventsExecutor

        executor = EventsExecutor()
    else:
        executor = SingleThreadedExecutor()
    if not configuration.gestures_in_driver:
        executor.add_node(GestureNode(load_gesture_library()))
    executor.add_node(node)
    calls: list[tuple[float, object]] = []
    started_s, cpu0 = time.monotonic(), _process_cpu_s()
    next_call = started_s + 3.0  # let discovery settle
    while not stop.is_set():
        executor.spin_once(timeout_sec=0.01)
        if time.monotonic() >= next_call and all(c.service_is_ready() for c in clients):
            calls.append((time.monotonic(), clients[len(calls) % 2].call_async(Trigger.Request())))
            next_call = float("inf") if configuration.holding else calls[-1][0] + 0.5
    # Refused calls (the driver not matched yet) moved nothing: only accepted ones are timed.
    accepted = [t for t, future in calls if future.done() and future.result().success]
    cpu = (_process_cpu_s() - cpu0) / (time.monotonic() - started_s)
    np.savez(record, calls=np.array(accepted), received=np.array(list(received.values())), cpu=cpu)
    executor.shutdown()
    rclpy.try_shutdown()


# ---- process B: the driver under test ---------------------------------------------------------------


def _rss_mb() -> float:
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    return float("nan")


@dataclass(frozen=True)
class Configuration:
    name: str
    design: str = "thread"  # the reader thread publishes, or "executor": a 1 kHz timer does
    executor: str = "events"  # "events" (the default of `osor up`), "single" or "multi"
    load: bool = False  # one busy process per core competes
    joint_state_rate_hz: float = 200.0  # the default (config/nodes.yaml); 1000 times every frame
    realtime: bool = True  # the driver process runs SCHED_FIFO, as `osor up` runs it where permitted
    user_executor: str = "single"  # the user process's executor; "events" makes it a lighter load
    dds_events_batch: bool = True  # False: the DDS event threads keep the process's policy (osor_driver.realtime)
    recorder: bool = False  # the MCAP recorder in the driver's process, as `osor up --record` runs it
    own_core: bool = False  # the driver alone on the first core; the simulated hand and the user on the others
    gestures_in_driver: bool = False  # the gesture node on the driver's executor, as `osor up` runs it by default
    user_sensor_qos: bool = False  # the user subscribes to the sensor streams best effort, as REP 2003 advises
    holding: bool = False  # one gesture call, then none: the hand holds it (no command stream)


def _stolen_s() -> float:
    """CPU time the hypervisor gave to others while this machine's CPUs wanted to run, all CPUs (/proc/stat)."""
    fields = Path("/proc/stat").read_text().split("\n", 1)[0].split()
    return int(fields[8]) / os.sysconf("SC_CLK_TCK")


def _thread_cpu_s(native_id: int) -> float:
    """CPU time (user + system) of one thread of this process, from /proc."""
    fields = Path(f"/proc/self/task/{native_id}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _thread_preemptions(native_id: int) -> int:
    """How often one thread of this process was switched out while it could still run."""
    for line in Path(f"/proc/self/task/{native_id}/status").read_text().splitlines():
        if line.startswith("nonvoluntary_ctxt_switches:"):
            return int(line.split()[1])
    return 0


def _dds_event_threads_back_to_the_process_policy() -> None:
    """Undo osor_driver.realtime's measure, for the comparison: the event threads as they were started."""
    from osor_driver.realtime import DDS_EVENT_THREAD_PREFIX, TASKS

    policy, param = os.sched_getscheduler(0), os.sched_getparam(0)
    for task in TASKS.iterdir():
        if (task / "comm").read_text().startswith(DDS_EVENT_THREAD_PREFIX):
            os.sched_setscheduler(int(task.name), policy, param)


def run_driver(link: str, seconds: float, configuration: Configuration) -> dict:
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import MultiThreadedExecutor, SingleThreadedExecutor
    from rclpy.parameter import Parameter

    from osor_driver.node import DriverNode
    from osor_driver.realtime import DEFAULT_REALTIME_PRIORITY, enter_realtime
    from osor_kinematics import load_hand_kinematics
    from osor_protocol.frames import FrameDecoder
    from osor_protocol.messages import Codec, MsgType

    design, executor_kind = configuration.design, configuration.executor
    every_cpu = os.sched_getaffinity(0)
    if configuration.own_core:  # before any thread starts: they inherit it
        os.sched_setaffinity(0, DRIVER_CPUS)
    if configuration.realtime and not enter_realtime(DEFAULT_REALTIME_PRIORITY):  # before any thread starts
        raise SystemExit("real-time scheduling is not permitted here: run the benchmark as root or with CAP_SYS_NICE")
    context = Context()
    rclpy.init(context=context)
    if executor_kind == "events":
        from rclpy.experimental import EventsExecutor

        executor = EventsExecutor(context=context)
    elif executor_kind == "multi":
        executor = MultiThreadedExecutor(context=context)
    else:
        executor = SingleThreadedExecutor(context=context)
    print(f"  the driver's executor: {type(executor).__name__}", file=sys.stderr)
    overrides = [
        Parameter("port", value=link),
        Parameter("joint_state_rate_hz", value=configuration.joint_state_rate_hz),
    ]
    # Preallocated and written through (np.full touches every page), so the driver's memory, not the
    # benchmark's record, shows in the RSS figures.
    capacity = int((seconds + 10) * 1100)
    published_keys, published_at = np.full(capacity, -1, np.int64), np.full(capacity, np.nan)
    read_at = np.full(capacity, np.nan)  # when the driver read the frame's bytes
    count = [0]
    events = int((seconds + 10) * 150)  # setpoint writes and commands: at most 100 Hz each while slewing
    writes, received = np.full(events, np.nan), np.full(events, np.nan)
    counts = {"writes": 0, "received": 0}

    def note(times: np.ndarray, name: str) -> None:
        if counts[name] < times.size:
            times[counts[name]] = time.monotonic()
            counts[name] += 1

    def record(sample: object) -> None:
        i = count[0]
        if i < capacity:
            published_keys[i], published_at[i], read_at[i] = sample.device_time_us, time.monotonic(), sample.read_time_s
            count[0] = i + 1

    node = DriverNode(load_hand_kinematics(), context=context, parameter_overrides=overrides)
    if not configuration.dds_events_batch:
        _dds_event_threads_back_to_the_process_policy()
    if configuration.gestures_in_driver:
        from osor_gestures.library import load_gesture_library
        from osor_gestures.node import GestureNode

        gestures = GestureNode(load_gesture_library(), context=context)
        executor.add_node(gestures)
    recorder = None
    if configuration.recorder:
        from osor_record.node import RecorderNode

        recording = tempfile.TemporaryDirectory()
        path = Parameter("path", value=f"{recording.name}/bench.mcap")
        recorder = RecorderNode(context=context, parameter_overrides=[path])
        executor.add_node(recorder)
    publish = node.runner._publish  # what the runner calls with every step's result
    current: list = [None]  # the sample being published

    class TimedJointPublisher:  # timestamps the moment JointState's publish() returns
        def __init__(self, publisher: object) -> None:
            self._publisher = publisher

        def publish(self, msg: object) -> None:
            self._publisher.publish(msg)
            record(current[0])

    node._joint_pub = TimedJointPublisher(node._joint_pub)

    def publish_timed(result: object) -> None:
        for sample in result.samples:
            current[0] = sample
            publish(type(result)(samples=[sample]))
        if result.setpoints_pa is not None or result.refusal is not None:
            publish(type(result)(setpoints_pa=result.setpoints_pa, refusal=result.refusal))

    if design == "thread":
        node.runner._publish = publish_timed
    else:  # hand results to the executor, which publishes them from a 1 kHz timer
        queue: deque = deque(maxlen=10_000)
        node.runner._publish = queue.append

        def drain() -> None:
            while queue:
                publish_timed(queue.popleft())

        node.create_timer(0.001, drain)
    last_written = [np.zeros(12)]
    write, command = node.link.write, node.runner.command
    wire, codec = FrameDecoder(), Codec(12, 13)

    def write_timed(data: bytes) -> None:  # when a setpoint frame that changed some channel was written
        write(data)
        for frame in wire.feed(data):
            if frame.msg_type == MsgType.SETPOINTS:
                pressure_pa = codec.decode(frame.msg_type, frame.payload).pressure_pa  # integer Pa, as sent
                if np.any(pressure_pa != last_written[0]):
                    note(writes, "writes")
                last_written[0] = pressure_pa

    def command_timed(pressure_pa: np.ndarray) -> object:  # when the executor hands the driver a command
        note(received, "received")
        return command(pressure_pa)

    node.link.write, node.runner.command = write_timed, command_timed
    executor.add_node(node)
    spinning = threading.Event()
    spinning.set()

    def spin() -> None:  # our own loop: EventsExecutor.shutdown() hangs while spin() runs
        while spinning.is_set():
            executor.spin_once(timeout_sec=0.05)

    spinner = threading.Thread(target=spin, daemon=True)
    spinner.start()
    time.sleep(2.0)  # warm up, let the user process discover us
    reader = node.runner._thread.native_id
    usage0, wall0, rss0 = resource.getrusage(resource.RUSAGE_SELF), time.monotonic(), _rss_mb()
    reader0, preempted0, stolen0 = _thread_cpu_s(reader), _thread_preemptions(reader), _stolen_s()
    lost0 = node.core.counters.frames_lost
    count[0] = 0
    time.sleep(seconds)
    usage1, wall1, rss1 = resource.getrusage(resource.RUSAGE_SELF), time.monotonic(), _rss_mb()
    reader1, preempted1, stolen1 = _thread_cpu_s(reader), _thread_preemptions(reader), _stolen_s()
    recorded = count[0]  # one snapshot: the reader thread keeps recording
    result = {
        "published": list(zip(published_keys[:recorded].tolist(), published_at[:recorded].tolist(), strict=True)),
        "read_at": read_at[:recorded].tolist(),
        "writes": writes[: counts["writes"]].copy(),
        "received": received[: counts["received"]].copy(),
        "cpu": ((usage1.ru_utime + usage1.ru_stime) - (usage0.ru_utime + usage0.ru_stime)) / (wall1 - wall0),
        "reader_cpu": (reader1 - reader0) / (wall1 - wall0),
        "preemptions_hz": (preempted1 - preempted0) / (wall1 - wall0),
        "stolen": (stolen1 - stolen0) / (wall1 - wall0) / (os.cpu_count() or 1),
        "frames_lost": node.core.counters.frames_lost - lost0,
        "late": node.core.counters.late_frames,
        "rss_mb": (rss0, rss1),
        "window": (wall0, wall1),
    }
    node.shutdown()
    spinning.clear()
    spinner.join(timeout=5)
    executor.shutdown()
    node.destroy_node()
    if configuration.gestures_in_driver:
        gestures.destroy_node()
    if recorder is not None:
        recorder.close()
        recorder.destroy_node()
        recording.cleanup()
    rclpy.try_shutdown(context=context)
    if configuration.realtime:
        os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
    os.sched_setaffinity(0, every_cpu)
    return result


def _start_on(process: mp.Process, cpus: set[int] | None) -> None:
    """Start a child on these CPUs (it inherits those of the thread that starts it)."""
    every_cpu = os.sched_getaffinity(0)
    if cpus:
        os.sched_setaffinity(0, cpus)
    try:
        process.start()
    finally:
        os.sched_setaffinity(0, every_cpu)


def speed_reference_us() -> float:
    """The driver's own hot work timed alone, just before a row: one batch of 5 frames through the
    hinge filter, fastest of 10 runs of 200. The machine's speed drifts by up to 1.5x within hours,
    and this shows in which phase a row was measured."""
    from osor_estimator import HingeFilter, JointFrames
    from osor_kinematics import load_hand_kinematics
    from osor_kinematics.hand import STANDARD_GRAVITY_M_S2

    rng = np.random.default_rng(0)
    accel = rng.normal(0.0, 0.1, (5, 13, 3)) + np.array([0.0, 0.0, STANDARD_GRAVITY_M_S2])
    gyro, valid, dt_s = rng.normal(0.0, 0.01, (5, 13, 3)), np.ones((5, 13), bool), np.full(5, 1e-3)
    estimator = HingeFilter(JointFrames.from_kinematics(load_hand_kinematics()))
    fastest = np.inf
    for _ in range(10):
        start = time.perf_counter()
        for _ in range(200):
            estimator.update_batch(accel, gyro, valid, dt_s)
        fastest = min(fastest, (time.perf_counter() - start) / 200)
    return fastest * 1e6


def measure(seconds: float, configuration: Configuration) -> dict:
    reference_us = speed_reference_us()
    spawn = mp.get_context("spawn")  # never fork a process that has started DDS threads
    others = os.sched_getaffinity(0) - DRIVER_CPUS if configuration.own_core else None
    with tempfile.TemporaryDirectory() as tmp:
        link, sim_record, user_record = f"{tmp}/hand", f"{tmp}/sim.npz", f"{tmp}/user.npz"
        stop = spawn.Event()
        sim = spawn.Process(target=simulator, args=(link, sim_record, stop))
        _start_on(sim, others)
        while not Path(link).exists():
            time.sleep(0.01)
        person = spawn.Process(target=user, args=(user_record, stop, configuration))
        _start_on(person, others)
        hogs = []
        if configuration.load:
            code = LOAD.format(seconds=seconds + 10)
            hogs = [subprocess.Popen([sys.executable, "-c", code]) for _ in range(os.cpu_count() or 2)]
        result = run_driver(link, seconds, configuration)
        stop.set()
        for process in (person, sim):
            process.join(timeout=20)
        for hog in hogs:
            hog.kill()
        sent, used = np.load(sim_record), np.load(user_record)
    return {**_summarise(result, sent, used), "reference_us": reference_us}


def _summarise(result: dict, sent: np.lib.npyio.NpzFile, used: np.lib.npyio.NpzFile) -> dict:
    keys = sent["device_time_us"].tolist()
    sent_at = dict(zip(keys, zip(sent["sent_s"].tolist(), sent["returned_s"].tolist(), strict=True), strict=True))
    pairs = zip(result["published"], result["read_at"], strict=True)
    joined = [(t - sent_at[k][0], t - sent_at[k][1], t - r) for (k, t), r in pairs if k in sent_at]
    latency, after_write, processing = (np.array(part) for part in zip(*joined, strict=True))
    waiting = latency - processing
    print(
        "  frame written -> read (waiting for the read) p50 / p99 / p99.9: "
        f"{np.percentile(waiting, 50) * 1e3:.2f} / {np.percentile(waiting, 99) * 1e3:.2f} / "
        f"{np.percentile(waiting, 99.9) * 1e3:.2f} ms; read -> published (the work) "
        f"{np.percentile(processing, 50) * 1e3:.2f} / {np.percentile(processing, 99) * 1e3:.2f} / "
        f"{np.percentile(processing, 99.9) * 1e3:.2f} ms; timed after the write instead, p50 / p99 / p99.9 "
        f"{np.percentile(after_write, 50) * 1e3:.2f} / {np.percentile(after_write, 99) * 1e3:.2f} / "
        f"{np.percentile(after_write, 99.9) * 1e3:.2f} ms",
        file=sys.stderr,
    )
    writes = np.array(result["writes"])
    start, end = result["window"]
    calls = used["calls"][(used["calls"] > start) & (used["calls"] < end - 0.5)]
    print(
        f"  ({used['calls'].size} calls in total, {calls.size} in the window, {writes.size} setpoint writes; "
        f"user process {used['cpu'] * 100:.0f} % of a core, received {int(used['received'].sum())} messages; "
        f"simulated hand {sent['cpu'] * 100:.0f} %)",
        file=sys.stderr,
    )
    wire, in_driver = [], []  # call -> wire, and of it: the driver has the command -> wire
    received = result["received"]
    for call in calls:
        after, got = writes[writes > call], received[received > call]
        if after.size:
            wire.append(after[0] - call)
            if got.size and got[0] < after[0]:
                in_driver.append(after[0] - got[0])
    wire, in_driver = np.array(wire), np.array(in_driver)
    print(f"  service -> wire, slowest (ms): {np.round(np.sort(wire)[-3:] * 1e3, 1).tolist()}", file=sys.stderr)
    print(f"  calls at (s into the window): {np.round(calls - start, 2).tolist()}", file=sys.stderr)
    print(f"  wire (ms): {np.round(wire * 1e3, 1).tolist()}", file=sys.stderr)
    pct = lambda values, q: float(np.percentile(values, q) * 1e3) if values.size else float("nan")  # noqa: E731
    return {
        "frames": latency.size,
        "p50": pct(latency, 50), "p99": pct(latency, 99), "p999": pct(latency, 99.9), "max": pct(latency, 100),
        "wire_p50": pct(wire, 50), "wire_p99": pct(wire, 99), "calls": wire.size,
        "driver_wire_p50": pct(in_driver, 50), "driver_wire_p99": pct(in_driver, 99),
        "cpu": result["cpu"] * 100, "reader_cpu": result["reader_cpu"] * 100,
        "preemptions_hz": result["preemptions_hz"], "stolen": result["stolen"] * 100,
        "lost": result["frames_lost"], "late": result["late"],
        "rss": result["rss_mb"], "overruns": int(sent["overruns"]),
        "sim_cpu": float(sent["cpu"]) * 100, "user_cpu": float(used["cpu"]) * 100,
    }  # fmt: skip


#: The rows of the table, in order (bench/interleave_driver.py compares any of them).
CONFIGURATIONS: tuple[Configuration, ...] = (
    Configuration("the design: reader thread publishes, EventsExecutor, SCHED_FIFO (osor up's default)"),
    Configuration("the design at normal priority (osor up --realtime-priority 0)", realtime=False),
    Configuration("reader thread publishes, SingleThreadedExecutor", executor="single"),
    Configuration("reader thread publishes, MultiThreadedExecutor", executor="multi"),
    Configuration(
        "executor publishes from a 1 kHz timer, SingleThreadedExecutor", design="executor", executor="single"
    ),
    Configuration("the design, JointState at 1 kHz (every frame)", joint_state_rate_hz=1000.0),
    Configuration(
        "the design at normal priority, DDS event thread left SCHED_OTHER", realtime=False, dds_events_batch=False
    ),
    Configuration("the design, the user process on the EventsExecutor (a lighter load)", user_executor="events"),
    Configuration(
        "the design, the user subscribes best effort (SensorDataQoS, as REP 2003 advises)", user_sensor_qos=True
    ),
    Configuration("the design, holding one gesture (one service call, then no commands)", holding=True),
    Configuration(
        "the design, holding one gesture, the user subscribes best effort", holding=True, user_sensor_qos=True
    ),
    Configuration("the design, the MCAP recorder in the driver's process", recorder=True),
    Configuration("the design, the gesture node in the driver's process", gestures_in_driver=True),
    Configuration("the design, the driver on a core of its own (the other processes on the other)", own_core=True),
    Configuration("the design on a core of its own, at normal priority", own_core=True, realtime=False),
    Configuration("the design, 2 busy processes competing", load=True),
    Configuration("the design, 2 busy processes competing, at normal priority", load=True, realtime=False),
)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seconds", type=float, default=20.0, help="measurement window per configuration")
    parser.add_argument("--soak-seconds", type=float, default=600.0, help="soak duration (0 skips it)")
    parser.add_argument("--soak-only", action="store_true", help="skip the configuration comparison")
    parser.add_argument("--only", default="", help="run only the configurations whose name contains this")
    args = parser.parse_args()
    print(
        f"Measured {time.strftime('%Y-%m-%d')} on {os.cpu_count()} cores, {args.seconds:.0f} s per configuration, "
        "1 kHz telemetry, the default output rates (JointState 200 Hz, pressures 100 Hz, 13 Imu at 50 Hz) unless "
        "stated, every topic subscribed from another process.\n"
    )
    print(
        "| configuration | telemetry -> publish p50 / p99 / p99.9 / max (ms) | service -> wire p50 / p99 (ms) "
        "| of which command received -> wire p50 / p99 (ms) | driver CPU (% of a core): all threads / read thread "
        "| read thread preempted (/s) | frames lost | late, not published | CPU time stolen by the host (%) "
        "| speed reference (µs) |"
    )
    print("|---|---|---|---|---:|---:|---:|---:|---:|---:|")
    chosen = [c for c in CONFIGURATIONS if args.only in c.name and not args.soak_only]
    for configuration in chosen:
        name = configuration.name
        try:
            r = measure(args.seconds, configuration)
        except Exception as error:  # a configuration that cannot run is reported, not hidden
            print(f"| {name} | failed: {type(error).__name__}: {error} | | | | | | | | |")
            continue
        latency = f"{r['p50']:.2f} / {r['p99']:.2f} / {r['p999']:.2f} / {r['max']:.1f}"
        wire = f"{r['wire_p50']:.2f} / {r['wire_p99']:.2f} ({r['calls']} calls)"
        in_driver = f"{r['driver_wire_p50']:.2f} / {r['driver_wire_p99']:.2f}"
        cpu = f"{r['cpu']:.0f} / {r['reader_cpu']:.0f}"
        preempted = f"{r['preemptions_hz']:.0f}"
        machine = [f"{r['stolen']:.1f}", f"{r['reference_us']:.0f}"]
        row = [name, latency, wire, in_driver, cpu, preempted, r["lost"], r["late"], *machine]
        print("| " + " | ".join(str(cell) for cell in row) + " |", flush=True)
    if args.soak_seconds > 0:
        r = measure(args.soak_seconds, Configuration("soak"))
        growth = r["rss"][1] - r["rss"][0]
        print(
            f"\nSoak, {args.soak_seconds:.0f} s at 1 kHz (the design): {r['frames']} JointStates, frames lost "
            f"{r['lost']}, late {r['late']}, simulator overruns {r['overruns']}; latency p50 / p99 / p99.9 / max "
            f"{r['p50']:.2f} / {r['p99']:.2f} / {r['p999']:.2f} / {r['max']:.1f} ms; driver CPU {r['cpu']:.0f} % "
            f"(read thread {r['reader_cpu']:.0f} %); CPU time stolen by the host {r['stolen']:.1f} %; "
            f"speed reference {r['reference_us']:.0f} µs; "
            f"RSS {r['rss'][0]:.1f} -> {r['rss'][1]:.1f} MB ({growth:+.1f} MB)."
        )


if __name__ == "__main__":
    main()

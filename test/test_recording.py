"""rosbag2 (MCAP) recording, read back by rosbags and, independently, by mcap-ros2-support."""

import os
import signal
import subprocess
import sys

import pytest
import yaml

rclpy = pytest.importorskip("rclpy")
pytest.importorskip("rosbags")
from geometry_msgs.msg import PoseStamped  # noqa: E402
from rosbags.rosbag2 import Reader  # noqa: E402
from std_msgs.msg import String  # noqa: E402

from ice_melt_msgs.msg import MeltStats  # noqa: E402
from ice_melt_msgs.srv import Step  # noqa: E402
from ice_melt_sim.ros.recorder import BagRecorder  # noqa: E402
from conftest import Client, node_scene, start_node  # noqa: E402

OUTPUTS = {"/particles": "sensor_msgs/msg/PointCloud2", "/ice_bodies": "ice_melt_msgs/msg/IceBodyArray",
           "/ice_body_poses": "geometry_msgs/msg/PoseArray", "/melt_stats": "ice_melt_msgs/msg/MeltStats",
           "/heat_sources/state": "ice_melt_msgs/msg/HeatSourceArray", "/clock": "rosgraph_msgs/msg/Clock"}


def read_rosbags(path):
    out = {}
    with Reader(path) as r:
        types = {c.topic: c.msgtype for c in r.connections}
        for conn, t, raw in r.messages():
            out.setdefault(conn.topic, []).append((t, bytes(raw)))
    return types, out


def read_mcap(path):
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    (f,) = [p for p in os.listdir(path) if p.endswith(".mcap")]
    out = {}
    with open(os.path.join(path, f), "rb") as fh:
        for _, ch, _, dec in make_reader(fh, decoder_factories=[DecoderFactory()]).iter_decoded_messages():
            out.setdefault(ch.topic, []).append(dec)
    return out


@pytest.fixture()
def scene_file(tmp_path):
    p = tmp_path / "rec.yaml"
    p.write_text(yaml.safe_dump(node_scene()))
    return p


def stop(proc, sig=signal.SIGINT):
    proc.send_signal(sig)
    try:
        out, _ = proc.communicate(timeout=30)
    except subprocess.TimeoutExpired:
        proc.kill()
        out, _ = proc.communicate()
    return out


def test_node_bag_holds_what_it_published_and_the_commands(ros, scene_file, tmp_path):
    bag = tmp_path / "bag"
    proc = start_node(scene_file, "-p", "paused:=true", "-p", f"record_bag:={bag}")
    c = Client("rec_client")
    try:
        # matched (the very first frame, sent at start, may predate the match: compared below)
        assert c.wait_for(lambda: c.node.count_publishers("melt_stats") > 0 and
                          c.node.count_publishers("particles") > 0, 60.0)
        pub = c.publisher(PoseStamped, "heat_sources/heater/pose")
        m = PoseStamped()
        m.header.frame_id = "world"
        m.pose.position.x, m.pose.position.z, m.pose.orientation.w = 0.01, 0.05, 1.0
        pub.publish(m)
        c.spin(0.5)
        r = c.call(Step, "step", Step.Request(steps=5))
        assert r.success
        c.spin(1.0)
    finally:
        out = stop(proc)
        c.node.destroy_node()
    assert proc.returncode == 0, out[-3000:]
    types, msgs = read_rosbags(bag)
    for topic, typ in OUTPUTS.items():
        assert types[topic] == typ
        assert len(msgs[topic]) == 6  # the initial frame and one per step
    # payloads are what subscribers got: the clouds byte for byte, the stats step by step
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import PointCloud2

    got_clouds = [bytes(x.data) for x in c.msgs["particles"]]
    bag_clouds = [bytes(deserialize_message(raw, PointCloud2).data) for _, raw in msgs["/particles"]]
    assert len(got_clouds) >= 5 and bag_clouds[-len(got_clouds):] == got_clouds
    bag_steps = [deserialize_message(raw, MeltStats).step for _, raw in msgs["/melt_stats"]]
    assert bag_steps == [0, 1, 2, 3, 4, 5]
    assert [s.step for s in c.msgs["melt_stats"]] == bag_steps[-len(c.msgs["melt_stats"]):]
    stamps = [t for t, _ in msgs["/melt_stats"]]
    assert stamps == [round(k * 0.02 * 1e9) for k in range(6)]  # simulation time
    # the commands it received: the pose message and the step call
    assert types["/heat_sources/heater/pose"] == "geometry_msgs/msg/PoseStamped"
    assert len(msgs["/heat_sources/heater/pose"]) == 1
    events = [yaml.safe_load(deserialize_message(raw, String).data) for _, raw in msgs["/ice_melt_sim/commands"]]
    assert {"service": "step", "args": [5]}.items() <= events[0].items()
    # an independent reader decodes the same bag
    mc = read_mcap(bag)
    assert {t: len(v) for t, v in mc.items()} == {t: len(v) for t, v in msgs.items()}
    assert [d.step for d in mc["/melt_stats"]] == bag_steps
    assert mc["/particles"][-1].width == c.msgs["particles"][-1].width
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["storage_identifier"] == "mcap" and meta["message_count"] == sum(len(v) for v in msgs.values())


def test_node_killed_mid_run_leaves_a_complete_bag(ros, scene_file, tmp_path):
    bag = tmp_path / "bag"
    proc = start_node(scene_file, "-p", f"record_bag:={bag}")
    c = Client("kill_client")
    try:
        assert c.wait_for(lambda: c.node.count_publishers("melt_stats") > 0, 60.0)
        assert c.wait_for(lambda: len(c.msgs["melt_stats"]) >= 10, 60.0)  # running
    finally:
        out = stop(proc, signal.SIGINT)
        c.spin(0.3)
        c.node.destroy_node()
    assert proc.returncode == 0, out[-3000:]
    types, msgs = read_rosbags(bag)
    bag_steps = [s.step for s in read_mcap(bag)["/melt_stats"]]
    assert bag_steps == list(range(len(bag_steps)))  # nothing missing, in order
    # every message a subscriber saw before the signal is in the bag
    assert {s.step for s in c.msgs["melt_stats"]} <= set(bag_steps)
    assert len(set(len(v) for t, v in msgs.items() if t in OUTPUTS)) <= 2  # frames complete but the last


def test_headless_run_records_a_bag(tmp_path, scene_file, device):
    bag = tmp_path / "bag"
    r = subprocess.run([sys.executable, "-m", "ice_melt_sim.cli", "run", str(scene_file), "--duration", "0.1",
                        "--device", device, "--bag", str(bag), "--out", str(tmp_path / "out"), "--no-progress"],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    types, msgs = read_rosbags(bag)
    for topic, typ in OUTPUTS.items():
        assert types[topic] == typ and len(msgs[topic]) == 6
    assert len(read_mcap(bag)["/melt_stats"]) == 6
    again = subprocess.run([sys.executable, "-m", "ice_melt_sim.cli", "run", str(scene_file), "--duration", "0.02",
                            "--bag", str(bag), "--out", str(tmp_path / "out")], capture_output=True, text=True,
                           timeout=300)
    assert again.returncode == 2 and "exists" in again.stderr  # never overwrites a recording


def test_a_failing_write_stops_recording_not_the_simulation(tmp_path):
    logged = []
    rec = BagRecorder(tmp_path / "bag", log=logged.append)
    rec.write("/a", String(data="x"), 0)

    def full(*a, **k):
        raise OSError(28, "No space left on device")

    rec._writer.write = full
    rec.write("/a", String(data="y"), 1)
    rec.write("/a", String(data="z"), 2)  # no second report, no exception
    assert rec.failed and len(logged) == 1 and "No space left" in logged[0]
    rec.close()


def fast_scene():
    s = node_scene()
    s.update(name="kill", fluid_enabled=False, time_step_s=0.05)
    return s


def test_sigkill_mid_run_loses_at_most_the_last_second(ros, tmp_path):
    # SIGKILL: no handler runs, the MCAP has no summary or footer. The recorder closed a chunk and
    # flushed every second of simulated time; bag-repair rebuilds a complete bag from those.
    scene = tmp_path / "kill.yaml"
    scene.write_text(yaml.safe_dump(fast_scene()))
    bag = tmp_path / "bag"
    proc = start_node(scene, "-p", f"record_bag:={bag}", "-r", "__ns:=/killed")
    c = Client("sigkill_client", namespace="/killed")
    try:
        try:
            assert c.wait_for(lambda: c.msgs["melt_stats"] and c.msgs["melt_stats"][-1].sim_time_s >= 3.0, 120.0)
            seen = c.msgs["melt_stats"][-1].sim_time_s
        finally:
            # Our readers go before the node is killed: destroying them while Fast DDS is still taking
            # in the dead writer's last samples (or dropping its participant) once segfaulted this
            # process (CI, 2026-12-21), and a crashed worker hangs pytest-xdist's loadscope.
            c.node.destroy_node()
        proc.send_signal(signal.SIGKILL)
        proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    from rosbags.rosbag2 import ReaderError

    with pytest.raises((ReaderError, FileNotFoundError)):  # as left: no reader opens it (no metadata, no footer)
        read_rosbags(bag)
    r = subprocess.run([sys.executable, "-m", "ice_melt_sim.cli", "bag-repair", str(bag)], capture_output=True,
                       text=True, timeout=300)
    assert r.returncode == 0 and "was cut" in r.stderr, r.stderr
    types, msgs = read_rosbags(bag)
    stamps = [t * 1e-9 for t, _ in msgs["/killed/melt_stats"]]
    assert stamps == sorted(stamps) and stamps[0] == 0.0
    assert stamps[-1] >= seen - 1.0 - 1e-9  # at most the last second lost
    steps = [s.step for s in read_mcap(bag)["/killed/melt_stats"]]  # and mcap's own reader agrees
    assert steps == list(range(len(steps))) and len(steps) == len(stamps)
    # frames complete but the last (its cloud may be in, its stats not)
    assert len(steps) <= len(msgs["/killed/particles"]) <= len(steps) + 1


def test_a_bag_cut_anywhere_is_repaired_up_to_its_last_checkpoint(tmp_path):
    from shutil import copytree

    from ice_melt_sim.ros.recorder import repair_bag

    rec = BagRecorder(tmp_path / "bag")
    for k in range(500):  # 5 s at 100 Hz, never closed (a full disk or a kill)
        rec.write("/a", String(data=f"m{k}" * 50), round(k * 0.01 * 1e9))
    assert rec.checkpoints == 4
    size = (tmp_path / "bag" / "bag.mcap").stat().st_size
    for frac in (1.0, 0.7, 0.3):
        cut = tmp_path / f"cut{frac}"
        copytree(tmp_path / "bag", cut)
        f = next(cut.glob("*.mcap"))
        f.rename(cut / "cut.mcap")  # (any name)
        with open(cut / "cut.mcap", "r+b") as fh:
            fh.truncate(int(size * frac))
        r = repair_bag(cut)
        types, msgs = read_rosbags(cut)
        got = [deserialize(raw) for _, raw in msgs["/a"]]
        assert got == [f"m{k}" * 50 for k in range(len(got))]  # a prefix, nothing garbled
        assert r["messages"] == len(got) and (cut / "cut.mcap.damaged").exists()
        if frac == 1.0:
            assert r["end_time_s"] >= 4.0 - 1e-9  # everything up to the last checkpoint (t = 4 s)
    rec.close()


def deserialize(raw):
    from rclpy.serialization import deserialize_message

    return deserialize_message(raw, String).data


def test_replay_refuses_bad_bags_and_overwrites_cleanly(tmp_path):
    def replay(*args):
        return subprocess.run([sys.executable, "-m", "ice_melt_sim.cli", "replay", *map(str, args)],
                              capture_output=True, text=True, timeout=120)
    bad = tmp_path / "bad"
    bad.mkdir()
    (bad / "metadata.yaml").write_text("rosbag2_bagfile_information: [1, 2\n")
    (bad / "bad.mcap").write_bytes(b"\x89MCAP0\r\n" + bytes(100))
    r = replay(bad, "--stats")
    assert r.returncode == 2 and "cannot read it as a bag" in r.stderr and "Traceback" not in r.stderr
    # other kinds of broken bag: empty, metadata only, random bytes, a real bag cut short
    kinds = {"empty": {}, "meta_only": {"metadata.yaml": b"rosbag2_bagfile_information: {version: 9}\n"},
             "random": {"metadata.yaml": bytes(range(256)), "random.mcap": bytes(range(256)) * 4}}
    for name, files in kinds.items():
        d = tmp_path / name
        d.mkdir()
        for f, data in files.items():
            (d / f).write_bytes(data)
        r = replay(d, "--stats")
        assert r.returncode in (1, 2) and "Traceback" not in r.stderr and r.stderr.strip(), (name, r.stderr)
    out = tmp_path / "exists.rrd"
    out.write_text("keep me")
    r = replay(bad, "--rerun", out)
    assert r.returncode == 2 and "--force" in r.stderr and out.read_text() == "keep me"
    r = replay(bad, "--rerun", tmp_path)
    assert r.returncode == 2 and "is a folder" in r.stderr
    r = replay(tmp_path / "exists.rrd", "--stats")
    assert r.returncode == 2 and "not a bag folder" in r.stderr


def test_reset_starts_a_new_episode_in_bag_and_rerun(ros, tmp_path, monkeypatch):
    monkeypatch.setenv("HOME", str(tmp_path))
    monkeypatch.setenv("RERUN_ANALYTICS", "false")
    scene = tmp_path / "ep.yaml"
    scene.write_text(yaml.safe_dump(fast_scene()))
    bag, rrd = tmp_path / "bag", tmp_path / "live.rrd"
    proc = start_node(scene, "-p", "paused:=true", "-p", f"record_bag:={bag}", "-p", f"rerun:=save:{rrd}",
                      "-p", "rerun_rate_hz:=0.0", "-r", "__ns:=/episodes")
    c = Client("episode_client", namespace="/episodes")
    try:
        resets = c.ready("/episodes")  # (a reset, or more if discovery lost a frame: episode 1 starts here)
        for n in (3, 2):
            assert c.call(Step, "/episodes/step", Step.Request(steps=n)).success
            from std_srvs.srv import Trigger

            assert c.call(Trigger, "/episodes/reset", Trigger.Request()).success
    finally:
        stop(proc)
        c.node.destroy_node()
    dt = 0.05
    episodes = sorted(p for p in tmp_path.iterdir() if p.name.startswith("bag"))
    n = resets + 3
    assert [p.name for p in episodes] == ["bag"] + [f"bag.{k}" for k in range(1, n)]
    steps = []
    for ep in episodes:
        types, msgs = read_rosbags(ep)  # every episode is a complete bag
        stamps = [t for t, _ in msgs["/episodes/melt_stats"]]
        assert stamps == sorted(set(stamps)) and stamps[0] == 0  # no duplicate stamps, from t = 0
        steps.append(len(stamps) - 1)
    # start; reset(s), 3 steps; reset, 2 steps; reset: each run in its own bag
    assert steps == [0] * resets + [3, 2, 0]
    files = sorted(p.name for p in tmp_path.glob("live*.rrd"))
    assert files == sorted(["live.rrd"] + [f"live.{k}.rrd" for k in range(1, n)])
    from test_rerun import rrd_positions

    times = [sorted(rrd_positions(tmp_path / f"live.{k}.rrd")) for k in (resets, resets + 1)]
    assert times[0] == pytest.approx([0.0, dt, 2 * dt, 3 * dt]) and times[1] == pytest.approx([0.0, dt, 2 * dt])


def test_record_topics_and_compression(ros, tmp_path):
    scene = tmp_path / "sel.yaml"
    scene.write_text(yaml.safe_dump(fast_scene()))
    bag = tmp_path / "bag"
    proc = start_node(scene, "-p", "paused:=true", "-p", f"record_bag:={bag}", "-p", "record_compression:=zstd",
                      "-p", "record_topics:=['*/melt_stats', '/clock']", "-r", "__ns:=/selected")
    c = Client("select_client", namespace="/selected")
    try:
        c.ready("/selected")
        assert c.call(Step, "/selected/step", Step.Request(steps=4)).success
    finally:
        stop(proc)
        c.node.destroy_node()
    episodes = sorted(p for p in tmp_path.iterdir() if p.name.startswith("bag"))
    types, msgs = read_rosbags(episodes[-1])
    assert set(types) == {"/selected/melt_stats", "/clock"}
    assert len(msgs["/selected/melt_stats"]) == 5
    assert [d.step for d in read_mcap(episodes[-1])["/selected/melt_stats"]] == [0, 1, 2, 3, 4]
    meta = (episodes[-1] / "metadata.yaml").read_text()
    raw = next(episodes[-1].glob("*.mcap")).read_bytes()
    assert b"zstd" in raw and "mcap" in meta  # chunks compressed (and still read by both readers)

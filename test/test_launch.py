"""Launch files and the RViz configuration, checked statically (the PyPI wheels have neither
launch nor rviz2, so they cannot run here): every executable, parameter, launch argument and
topic they name exists."""

import ast
import re
from pathlib import Path

import pytest
import yaml

pytest.importorskip("rcl_interfaces")  # (the node's parameter table: ROS messages)

ROOT = Path(__file__).resolve().parents[1]


def console_scripts():
    text = (ROOT / "setup.py").read_text()
    return set(re.findall(r'"([\w-]+) = ice_melt_sim\.', text))


def driver_parameters():
    text = (ROOT / "ice_melt_sim" / "demos" / "gripper_driver.py").read_text()
    from ice_melt_sim.demos.gripper_driver import GripperPlan

    return set(re.findall(r'declare_parameter\("(\w+)"', text)) | set(vars(GripperPlan()))


def node_parameters():
    from ice_melt_sim.ros.params import NODE_PARAMETERS, SCENE_PREFIX
    from ice_melt_sim.solver.model import LIVE_FIELDS

    return set(NODE_PARAMETERS) | {SCENE_PREFIX + p for p in LIVE_FIELDS}


def launch_calls(path):
    tree = ast.parse(path.read_text())
    calls = [n for n in ast.walk(tree) if isinstance(n, ast.Call) and isinstance(n.func, ast.Name)]
    kw = lambda call, name: next((k.value for k in call.keywords if k.arg == name), None)  # noqa: E731
    return tree, calls, kw


def test_launch_files_name_what_exists():
    scripts = console_scripts()
    params = {"ice_melt_node": node_parameters(), "ice_melt_gripper_driver": driver_parameters()}
    for path in sorted((ROOT / "launch").glob("*.launch.py")):
        tree, calls, kw = launch_calls(path)
        declared = {c.args[0].value for c in calls if c.func.id == "DeclareLaunchArgument"}
        used = {c.args[0].value for c in calls if c.func.id == "LaunchConfiguration"}
        assert used <= declared, (path.name, used - declared)
        nodes = [c for c in calls if c.func.id == "Node"]
        assert nodes, path.name
        for n in nodes:
            exe = kw(n, "executable").value
            if kw(n, "package").value != "ice_melt_sim":
                continue  # (rviz2: an external package)
            assert exe in scripts, (path.name, exe)
            for d in (x for x in ast.walk(n) if isinstance(x, ast.Dict)):
                names = {k.value for k in d.keys if isinstance(k, ast.Constant)}
                assert names <= params[exe], (path.name, exe, names - params[exe])
        assert "generate_launch_description" in {f.name for f in tree.body if isinstance(f, ast.FunctionDef)}


def test_parameter_files_name_what_exists():
    for name, f in (("params", ROOT / "config" / "params.yaml"), ("gripper", ROOT / "config" / "gripper_demo.yaml")):
        data = yaml.safe_load(f.read_text())
        for key, block in data.items():
            given = set(block["ros__parameters"])
            known = driver_parameters() if key == "gripper_driver" else node_parameters()
            assert given <= known, (name, key, given - known)


def test_rviz_config_shows_the_nodes_topics():
    from ice_melt_sim.ros.conversions import POINT_FIELDS

    cfg = yaml.safe_load((ROOT / "rviz" / "ice_melt.rviz").read_text())
    displays = {d["Class"]: d for d in cfg["Visualization Manager"]["Displays"]}
    topics = {(d["Class"], d.get("Topic", {}).get("Value")) for d in cfg["Visualization Manager"]["Displays"]}
    node_src = "".join((ROOT / "ice_melt_sim" / "ros" / f).read_text() for f in ("node.py", "publisher.py"))
    for cls, topic in (("rviz_default_plugins/PointCloud2", "particles"), ("rviz_default_plugins/PoseArray",
                                                                              "ice_body_poses"),
                       ("rviz_default_plugins/MarkerArray", "markers"),
                       ("rviz_default_plugins/MarkerArray", "surfaces")):
        assert (cls, "/" + topic) in topics
        assert f'"{topic}"' in node_src  # the node publishes it
    cloud = displays["rviz_default_plugins/PointCloud2"]
    assert cloud["Channel Name"] in {f.name for f in POINT_FIELDS}  # coloured by temperature
    assert "rviz_default_plugins/TF" in displays and cfg["Visualization Manager"]["Global Options"]["Fixed Frame"] == "world"

"""ament_python package: `colcon build` on a ROS 2 Jazzy install, or `pip install -e .` in a venv."""

from glob import glob

from setuptools import find_packages, setup

package_name = "ice_melt_sim"


def tree(pattern):
    return [f for f in glob(pattern, recursive=True) if not f.endswith("/")]


setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(include=["ice_melt_sim", "ice_melt_sim.*"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/config", tree("config/*.yaml")),
        ("share/" + package_name + "/config/scenes", tree("config/scenes/*.yaml")),
        ("share/" + package_name + "/config/meshes", tree("config/meshes/*")),
        ("share/" + package_name + "/launch", tree("launch/*.launch.py")),
        ("share/" + package_name + "/rviz", tree("rviz/*.rviz")),
    ],
    install_requires=["setuptools", "numpy", "warp-lang", "pydantic>=2", "pyyaml", "trimesh", "tqdm"],
    zip_safe=False,
    maintainer="ice_melt_sim developers",
    maintainer_email="dev@ice-melt-sim.invalid",
    description="GPU particle simulation of melting ice (Iwasaki et al. 2010) on NVIDIA Warp, with a ROS 2 node",
    license="Apache-2.0",
    tests_require=["pytest"],
    entry_points={
        "console_scripts": [
            "ice-melt-sim = ice_melt_sim.cli:main",
            "ice_melt_node = ice_melt_sim.ros.node:main",
            "ice_melt_gripper_driver = ice_melt_sim.demos.gripper_driver:main",
        ],
    },
)

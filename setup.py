"""ament_python build of the slipctl package (colcon, pip)."""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = "slipctl"

# Executables, as `ros2 run slipctl NAME` knows them.  colcon installs them under
# lib/slipctl/ (setup.cfg); pip ignores setup.cfg's install_scripts and puts them in
# bin/, which the `ros2` front (slipctl.cli.ros2) also searches.
EXECUTABLES = {
    "slipctl": "slipctl.cli.main:main",
    "ros2": "slipctl.cli.ros2:main",
    "controller": "slipctl.nodes.controller:main",
    "slip_estimator": "slipctl.nodes.slip_estimator:main",
    "inverse_kinematics": "slipctl.nodes.inverse_kinematics:main",
    "velocity_compensator": "slipctl.nodes.velocity_compensator:main",
    "wheel_command_mux": "slipctl.nodes.wheel_command_mux:main",
    "path_follower": "slipctl.nodes.path_follower:main",
    "recorder": "slipctl.nodes.recorder:main",
    "player": "slipctl.nodes.player:main",
    "sim_bridge": "sim_bridge.node:main",
    "foxglove_bridge": "slipctl.foxglove.bridge:main",
}

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test", "test.*"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + PACKAGE]),
        ("share/" + PACKAGE, ["package.xml"]),
        ("share/" + PACKAGE + "/config", sorted(glob("config/*.yaml"))),
        ("share/" + PACKAGE + "/config/sweeps", sorted(glob("config/sweeps/*.yaml"))),
        ("share/" + PACKAGE + "/config/rovers",
         sorted(glob("config/rovers/*.yaml") + glob("config/rovers/*.urdf"))),
    ],
    install_requires=["setuptools"],
    zip_safe=False,
    maintainer="slipctl developers",
    maintainer_email="dev@slipctl.invalid",
    description="Slip-ratio-coordinated control for planetary rovers (ROS 2 Jazzy)",
    license="Apache-2.0",
    entry_points={"console_scripts": [f"{k} = {v}" for k, v in EXECUTABLES.items()]},
)

"""ament_python build of the slipctl package (colcon, pip)."""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = "slipctl"

# Executables, as `ros2 run slipctl NAME` knows them.  colcon installs them under
# lib/slipctl/ (setup.cfg); pip ignores setup.cfg's install_scripts and puts them in
# bin/, which the `ros2` front (slipctl.cli.ros2) also searches.  Each goes through
# slipctl.start, which ends a program stopped while it is still importing quietly.
EXECUTABLES = {
    "slipctl": "slipctl.start:slipctl",
    "ros2": "slipctl.start:ros2",
    "controller": "slipctl.start:controller",
    "slip_estimator": "slipctl.start:slip_estimator",
    "soil_estimator": "slipctl.start:soil_estimator",
    "inverse_kinematics": "slipctl.start:inverse_kinematics",
    "velocity_compensator": "slipctl.start:velocity_compensator",
    "wheel_command_mux": "slipctl.start:wheel_command_mux",
    "path_follower": "slipctl.start:path_follower",
    "recorder": "slipctl.start:recorder",
    "player": "slipctl.start:player",
    "sim_bridge": "slipctl.start:sim_bridge",
    "foxglove_bridge": "slipctl.start:foxglove_bridge",
}

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test", "test.*"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + PACKAGE]),
        ("share/" + PACKAGE, ["package.xml"]),
        ("share/" + PACKAGE + "/config", sorted(glob("config/*.yaml") + glob("config/*.xml"))),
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

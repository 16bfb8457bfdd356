"""ament_python build script for amb_bringup (colcon build / ros2 run)."""

from setuptools import find_packages, setup

package_name = "amb_bringup"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test", "test.*"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="AMB twin maintainers",
    maintainer_email="maintainers@amb-twin.invalid",
    description="AMB twin front door: bringup, twin demo, rosbag2 recorder",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "bringup = amb_bringup.bringup:main",
            "twin_demo = amb_bringup.twin_demo:main",
            "bag_recorder = amb_bringup.bag_recorder:main",
        ],
    },
)

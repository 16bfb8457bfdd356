"""ament_python build script for amb_analysis (colcon build / ros2 run)."""

from setuptools import find_packages, setup

package_name = "amb_analysis"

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
    description="AMB closed-loop analyses, rerun views, analysis node and orbit viewer",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "analysis_node = amb_analysis.analysis_node:main",
            "orbit_viewer = amb_analysis.orbit_viewer:main",
        ],
    },
)

"""The four ROS packages are valid ament_python packages and colcon built them as such.

The manifest checks run anywhere. The install checks need `make setup` (colcon build
into install/) and are skipped when install/ is absent, e.g. when pytest is run
without make. A package.xml that fails validation is silently built by colcon as a
plain Python package, so the build type is read back from colcon's own log.
"""

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
SRC = ROOT / "ros2_ws" / "src"
INSTALL = ROOT / "install"
BUILD_LOG = ROOT / "log" / "latest_build" / "logger_all.log"

ENTRY_POINTS = {
    "amb_model": {"model_node": "amb_model.model_node:main"},
    "amb_controller": {"controller_node": "amb_controller.controller_node:main"},
    "amb_analysis": {
        "analysis_node": "amb_analysis.analysis_node:main",
        "orbit_viewer": "amb_analysis.orbit_viewer:main",
    },
    "amb_bringup": {
        "bringup": "amb_bringup.bringup:main",
        "twin_demo": "amb_bringup.twin_demo:main",
        "bag_recorder": "amb_bringup.bag_recorder:main",
    },
}
PACKAGES = sorted(ENTRY_POINTS)

needs_install = pytest.mark.skipif(
    not INSTALL.is_dir(),
    reason="install/ absent: run `make setup` (colcon build) to check the installed packages",
)


def test_the_workspace_holds_exactly_the_four_packages():
    found = sorted(p.parent.name for p in SRC.glob("*/package.xml"))
    assert found == ["amb_analysis", "amb_bringup", "amb_controller", "amb_model"], found


@pytest.mark.parametrize("pkg", PACKAGES)
def test_manifest_is_valid_ament_python(pkg):
    package_xml = pytest.importorskip("catkin_pkg.package")
    manifest = package_xml.parse_package(SRC / pkg / "package.xml")  # raises if invalid
    manifest.validate()
    assert manifest.name == pkg
    assert manifest.package_format == 3
    assert manifest.get_build_type() == "ament_python"
    exec_deps = {d.name for d in manifest.exec_depends}
    assert "rclpy" in exec_deps
    if pkg == "amb_analysis":
        assert {"amb_model", "amb_controller"} <= exec_deps
    if pkg == "amb_bringup":
        assert {"amb_model", "amb_controller", "amb_analysis"} <= exec_deps


@pytest.mark.parametrize("pkg", PACKAGES)
def test_package_sources_follow_ament_python_layout(pkg):
    base = SRC / pkg
    assert (base / "resource" / pkg).is_file()
    assert (base / pkg / "__init__.py").is_file()
    cfg = (base / "setup.cfg").read_text()
    assert f"script_dir=$base/lib/{pkg}" in cfg
    assert f"install_scripts=$base/lib/{pkg}" in cfg
    setup_py = (base / "setup.py").read_text()
    for name, target in ENTRY_POINTS[pkg].items():
        assert re.search(rf"{name}\s*=\s*{re.escape(target)}", setup_py), (name, target)


def _prefix(pkg):
    """The package's install prefix: isolated (default) or merged layout."""
    isolated = INSTALL / pkg
    return isolated if isolated.is_dir() else INSTALL


@needs_install
@pytest.mark.parametrize("pkg", PACKAGES)
def test_installed_with_ament_index_marker(pkg):
    prefix = _prefix(pkg)
    marker = prefix / "share" / "ament_index" / "resource_index" / "packages" / pkg
    assert marker.exists(), f"{marker} missing: colcon did not install {pkg} as a ROS package"
    assert (prefix / "share" / pkg / "package.xml").exists()


@needs_install
@pytest.mark.parametrize("pkg", PACKAGES)
def test_installed_console_scripts_where_ros2_run_looks(pkg):
    script_dir = _prefix(pkg) / "lib" / pkg
    assert script_dir.is_dir(), f"{script_dir} missing: setup.cfg script_dir not applied"
    for name in ENTRY_POINTS[pkg]:
        assert (script_dir / name).is_file(), f"{script_dir / name} missing"


@needs_install
@pytest.mark.parametrize("pkg", PACKAGES)
def test_colcon_built_as_ament_python(pkg):
    if not BUILD_LOG.is_file():
        pytest.skip(f"{BUILD_LOG} absent: no colcon build log to read the build type from")
    log = BUILD_LOG.read_text(errors="replace")
    pattern = rf"Building ROS package in '[^']*/{pkg}' with build type 'ament_python'"
    assert re.search(pattern, log), (
        f"colcon did not build {pkg} as ament_python (an invalid package.xml makes it "
        f"fall back to a plain Python build); see {BUILD_LOG}"
    )

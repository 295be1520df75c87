"""One version everywhere, and where the add-on looks for its compiled module (native.py).

The version is set once, in the add-on's manifest (docs/PACKAGING.md); the module built by
CMake, bl_info and the wheel list must all say the same. The loader runs in a subprocess with
a clean environment, so the test's own sys.path (conftest's build/python) does not leak in.
"""

import json
import pathlib
import re
import subprocess
import sys

import halfjoint

ROOT = pathlib.Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "scripts" / "packaging"))
import version  # noqa: E402

BUILT = pathlib.Path(halfjoint.__file__).parent  # the build the test session imports


def test_module_version_is_the_manifests():
    assert halfjoint.__version__ == version.manifest_version()


def test_bl_info_version_is_the_manifests():
    assert version.bl_info_version() == version.manifest_version()


def test_manifest_wheels_carry_the_version():
    text = pathlib.Path(version.MANIFEST).read_text()
    wheels = re.findall(r'"\./wheels/([^"]+)"', text)
    assert wheels, "blender_manifest.toml lists no wheels"
    for name in wheels:
        assert name.startswith(f"halfjoint-{version.manifest_version()}-cp3"), name
        assert name.endswith("-linux_x86_64.whl"), name


def _load(env_extra):
    """native.load() in a fresh Python with only addon/ on sys.path: (source, version, error)."""
    code = (
        "import json, sys; sys.path.insert(0, sys.argv[1])\n"
        "from halfjoint_fatigue import native\n"
        "native.load()\n"
        "print(json.dumps([native.source, native.version(), native.error]))\n"
    )
    env = {"PATH": "/usr/bin:/bin", "LANG": "C.UTF-8", **env_extra}
    out = subprocess.run(
        [sys.executable, "-c", code, str(ROOT / "addon")],
        env=env,
        capture_output=True,
        text=True,
        check=True,
        cwd="/",
    )
    return json.loads(out.stdout)


def test_halfjoint_build_is_looked_at_first():
    source, ver, error = _load({"HALFJOINT_BUILD": str(BUILT.parent)})
    assert error == ""
    assert source == f"HALFJOINT_BUILD build: {BUILT}"
    assert ver == version.manifest_version()


def test_missing_module_names_every_place_looked_at(tmp_path):
    empty = tmp_path / "empty-build"
    (empty / "python").mkdir(parents=True)
    source, ver, error = _load({"HALFJOINT_BUILD": str(empty)})
    assert (source, ver) == ("", "")
    py = f"{sys.version_info.major}.{sys.version_info.minor}"
    assert error.startswith(
        f"compiled module 'halfjoint' for Python {py} not importable; looked in "
    )
    assert f"HALFJOINT_BUILD build {empty / 'python'}: no halfjoint*.so" in error
    assert "the add-on's compiled/ folder" in error
    assert "sys.path (extension wheels): No module named 'halfjoint'" in error
    assert "bash scripts/build.sh" in error


def test_a_module_for_another_python_is_named(tmp_path):
    build = tmp_path / "build"
    (build / "python").mkdir(parents=True)
    other = "halfjoint.cpython-20-x86_64-linux-gnu.so"  # no such Python: never importable
    (build / "python" / other).write_bytes(b"")
    _, _, error = _load({"HALFJOINT_BUILD": str(build)})
    assert f"holds {other}, none of them halfjoint.cpython-{sys.version_info.major}" in error


def test_an_empty_build_does_not_claim_a_module_found_on_sys_path(tmp_path):
    # An extension's wheel is on sys.path (here: PYTHONPATH); HALFJOINT_BUILD names a build
    # without the module: the module is the wheel's, and said to be.
    empty = tmp_path / "empty-build"
    (empty / "python").mkdir(parents=True)
    source, ver, error = _load({"HALFJOINT_BUILD": str(empty), "PYTHONPATH": str(BUILT)})
    assert error == ""
    assert source == f"sys.path (extension wheels): {BUILT}"

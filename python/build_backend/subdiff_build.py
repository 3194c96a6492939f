"""The PEP 517 backend of `subdiff`: maturin, with MuJoCo to link against.

mujoco-rs links `libmujoco.so` from the folder `MUJOCO_DYNAMIC_LINK_DIR` names. The backend
points it at the workspace's `.mujoco/lib` when `cargo xtask setup` has filled it (so that pip
and cargo share one build of the crates), else at a copy of the library of the `mujoco==3.17.0`
wheel of the build environment, kept under `target/python/mujoco/`. Either is the file the
installed package loads at run time: `subdiff` imports `mujoco` first and its extension finds
the library already mapped, by its soname (or through an rpath to `site-packages/mujoco`).

`SUBDIFF_KERNELS=x86-64-v4` in the build's environment builds the networks with gemm's AVX-512
kernels (the crate's feature `avx512`; crates/nn/src/simd.rs); without it, or with
`x86-64-v3`, they run x86-64-v3 on every x86-64 CPU.
"""

import importlib.util
import os
import pathlib
import shutil

import maturin

MUJOCO_LIBRARY = "libmujoco.so.3.17.0"
ROOT = pathlib.Path(__file__).resolve().parents[2]


def _mujoco_link_dir():
    setup = ROOT / ".mujoco" / "lib"
    if (setup / MUJOCO_LIBRARY).is_file() and (setup / "libmujoco.so").exists():
        return setup
    spec = importlib.util.find_spec("mujoco")
    if spec is None or not spec.submodule_search_locations:
        raise RuntimeError("subdiff's build needs the mujoco==3.17.0 package (a build requirement)")
    wheel_library = pathlib.Path(next(iter(spec.submodule_search_locations))) / MUJOCO_LIBRARY
    if not wheel_library.is_file():
        raise RuntimeError(f"the mujoco package of the build has no {MUJOCO_LIBRARY}: {wheel_library}")
    folder = ROOT / "target" / "python" / "mujoco"
    copy = folder / MUJOCO_LIBRARY
    if not copy.is_file() or copy.read_bytes() != wheel_library.read_bytes():
        folder.mkdir(parents=True, exist_ok=True)
        partial = copy.with_suffix(".partial")
        shutil.copyfile(wheel_library, partial)
        partial.replace(copy)
    link = folder / "libmujoco.so"
    if not link.is_symlink():
        link.symlink_to(MUJOCO_LIBRARY)
    return folder


def _kernel_features():
    """maturin's arguments for the kernel level SUBDIFF_KERNELS asks for."""
    level = os.environ.get("SUBDIFF_KERNELS", "x86-64-v3")
    if level == "x86-64-v4":
        return "--features avx512"
    if level == "x86-64-v3":
        return ""
    raise RuntimeError(f"SUBDIFF_KERNELS={level}: the package builds x86-64-v3 (the default) or x86-64-v4")


def _with_mujoco(build):
    def wrapped(*args, **kwargs):
        os.environ.setdefault("MUJOCO_DYNAMIC_LINK_DIR", str(_mujoco_link_dir()))
        features = _kernel_features()
        if features:
            os.environ["MATURIN_PEP517_ARGS"] = f"{os.environ.get('MATURIN_PEP517_ARGS', '')} {features}".strip()
        return build(*args, **kwargs)

    wrapped.__name__ = build.__name__
    wrapped.__doc__ = build.__doc__
    return wrapped


build_wheel = _with_mujoco(maturin.build_wheel)
build_editable = _with_mujoco(maturin.build_editable)
prepare_metadata_for_build_wheel = maturin.prepare_metadata_for_build_wheel
prepare_metadata_for_build_editable = maturin.prepare_metadata_for_build_editable
get_requires_for_build_wheel = maturin.get_requires_for_build_wheel
get_requires_for_build_editable = maturin.get_requires_for_build_editable
build_sdist = maturin.build_sdist
get_requires_for_build_sdist = maturin.get_requires_for_build_sdist

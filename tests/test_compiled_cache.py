"""The compiled-code cache follows the code: an edited contact law is never served stale."""

import os
import shutil
import subprocess
import sys
from pathlib import Path

import hopper_sim
from hopper_sim import compiled_cache, run_file
from hopper_sim.fingerprint import COMPILED, code_fingerprint

# The elastic sphere law's force at an overlap, through dispatch.normal_force, which inlines the
# law from contact/laws.py: numba alone would check dispatch.py's stamp, not laws.py's.
FORCE = ("import numpy as np; from hopper_sim.contact.dispatch import normal_force; "
         "print(repr(normal_force(0, 0, 1e-4, 0.0, 1e5, 1e6, 0.0, 0.006, 1e-3, 1e-3, 0.0, 0.0, "
         "float('inf'), np.zeros((1, 3)), 0)[0]))")
LAW_LINE = "    f = f_hertz + beta * alpha * alpha_dot\n"


def _force(package_root):
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env["PYTHONPATH"] = str(package_root)
    out = subprocess.run([sys.executable, "-c", FORCE], env=env, capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    return float(out.stdout.strip())


def test_an_edited_law_is_compiled_afresh_not_served_from_the_cache(tmp_path):
    package = Path(hopper_sim.__file__).parent
    shutil.copytree(package, tmp_path / "hopper_sim", ignore=shutil.ignore_patterns("__pycache__"))
    before = _force(tmp_path)
    assert before == _force(tmp_path)  # the second call is served from the cache
    laws = tmp_path / "hopper_sim" / "contact" / "laws.py"
    text = laws.read_text()
    assert text.count(LAW_LINE) == 1
    laws.write_text(text.replace(LAW_LINE, LAW_LINE.replace("f_hertz", "2.0 * f_hertz")))
    assert _force(tmp_path) == 2.0 * before
    keys = sorted(p.name for p in (tmp_path / "hopper_sim" / "__pycache__" / "compiled").iterdir())
    assert len(keys) == 2, keys  # one directory per version of the compiled code


def test_the_cache_is_keyed_by_the_compiled_code_under_a_given_root(tmp_path):
    key = code_fingerprint(*COMPILED)
    assert compiled_cache.keyed_cache_dir(str(tmp_path)) == str(tmp_path / f"numba-{key}")
    assert key in compiled_cache.use_keyed_cache()  # this process's choice, made once


def test_kernel_variant_names_the_sub_models_the_engine_compiles_in():
    from hopper_sim.scene import config
    from hopper_sim.scene.build import build

    cases = {
        (): "sphere+plastic",
        ("material.model=elastic",): "sphere+elastic",
        ("particles.shape=disk", "material.model=elastic"): "disk+elastic",
        ("particles.shape=disk", "material.model=restitution"): "disk+restitution",
        ("material.tangential=constant",): "sphere+plastic+constant-kt",
        ("rolling.model=epsd2", "rolling.friction=0.05"): "sphere+plastic+rolling",
        ("plates.friction=0.2", "plates.load=0.1"): "sphere+plastic+plates",
        ("plates.friction=0.2", "plates.wedge=0.5", "particles.shape=disk",
         "material.model=elastic"): "disk+elastic+plates",
        ("plates.friction=0.2",): "sphere+plastic",  # no load, no wedge: no plate force
    }
    small = ["particles.count=20", "container.width=0.1", "container.height=0.1"]
    for overrides, name in cases.items():
        scene = config.resolve({}, small + list(overrides))
        assert run_file.kernel_variant(scene) == name, overrides
        compiled_in = (u is not None for u in build(scene).engine.units)
        assert run_file.variant_name(*compiled_in) == name, overrides


def test_a_run_waits_for_the_run_compiling_its_kernel_version_then_loads_it():
    import fcntl
    import threading
    import time

    from hopper_sim.scene import config

    scene = config.resolve({}, ["particles.count=20", "container.width=0.1", "container.height=0.1"])
    run_file.warm_kernels(scene)  # compiled (or loaded) beforehand: the timing is the lock's
    lock = Path(compiled_cache.use_keyed_cache()) / f"{run_file.kernel_variant(scene)}.lock"
    done = []
    with open(lock, "a") as held:
        fcntl.flock(held, fcntl.LOCK_EX)  # another run compiling this version
        waiter = threading.Thread(target=lambda: done.append(run_file.warm_kernels(scene)))
        waiter.start()
        time.sleep(1.0)
        assert waiter.is_alive() and not done
    waiter.join(timeout=60)
    assert done and done[0] >= 0.0
    # another version's lock does not hold it up
    other = config.resolve({}, ["particles.count=20", "container.width=0.1", "container.height=0.1",
                                "particles.shape=disk", "material.model=elastic"])
    assert run_file.kernel_variant(other) != run_file.kernel_variant(scene)
    with open(lock, "a") as held:
        fcntl.flock(held, fcntl.LOCK_EX)
        assert run_file.warm_kernels(other) >= 0.0

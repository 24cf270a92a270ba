"""An emitted gym module's size, import time and model-env speed (docs/benchmarks.md, "Emitted gym
module of a refined spec"): ``python benchmarks/gym_module.py OUT/<name>_env.py``, after
``scmgc compile SPEC --target gym -o OUT``. Speed: ``vector_env(64)``, 300 random joint actions
after one warm-up step, per second of wall time and per second of this process's CPU time (the
second is steadier on a loaded machine)."""

from __future__ import annotations

import argparse
import importlib.util
import time
from pathlib import Path

import numpy as np


def measure(path: Path, copies: int = 64, steps: int = 300) -> dict:
    start = time.perf_counter()
    spec = importlib.util.spec_from_file_location(f"emitted_{path.stem}", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    imported = time.perf_counter() - start
    vec = module.vector_env(copies)
    vec.reset(seed=0)
    rng = np.random.default_rng(0)

    def joint():
        return np.stack([rng.integers(0, n, copies) for n in vec.dynamics.n_actions], axis=1)

    vec.step(joint())  # the kernel compiles its guards on first use
    start, cpu = time.perf_counter(), time.process_time()
    for _ in range(steps):
        vec.step(joint())
    wall, cpu = time.perf_counter() - start, time.process_time() - cpu
    return {"bytes": path.stat().st_size, "import_s": imported, "steps_per_s": steps * copies / wall,
            "steps_per_cpu_s": steps * copies / cpu}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("module", type=Path, nargs="+")
    for path in parser.parse_args().module:
        m = measure(path)
        print(f"{path}: {m['bytes'] / 1e6:.3f} MB, import {m['import_s']:.2f} s, {m['steps_per_s']:,.0f} env steps/s "
              f"({m['steps_per_cpu_s']:,.0f} per CPU second)")


if __name__ == "__main__":
    main()

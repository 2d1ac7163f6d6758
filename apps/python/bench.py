"""Benchmarks of the Python bindings (figures recorded in the README, "Python").

    python apps/python/bench.py [--json]

- ``Pipeline.run`` over 10^5 inputs, Xu PCA -> Allegro joint to joint (the demo config): steps/s.
- One ``Pipeline.step`` call from Python: its time, and its overhead over the step itself (the
  per-step time inside ``run``).
- A synergy source written in Python (the same linear synergies as the demo's PCA, as numpy):
  its cost per step over the built-in.

Each figure is the best of several repeats (minimum wall time), on whatever machine runs it.
"""

import json
import sys
import time

import numpy as np

import synhand


def best(f, repeats):
    t = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        f()
        t = min(t, time.perf_counter() - t0)
    return t


class NumpyPca(synhand.SynergySource):
    """The demo's PCA synergies evaluated by numpy in Python."""

    def __init__(self, params, hand):
        super().__init__(params, hand)
        m = synhand.synergy_source(synhand.Config.shipped("demo"))
        self.mean, self.S = m.mean, m.basis
        self.input_names = m.input_names
        self.synergy_matrix_is_constant = True

    def decode(self, u):
        return self.mean + self.S @ u

    def synergy_matrix(self, z):
        return self.S


def main():
    as_json = "--json" in sys.argv
    n = 100_000
    cfg = synhand.Config.shipped("demo")
    pipe = synhand.Pipeline(cfg)
    rng = np.random.default_rng(0)
    U = rng.normal(scale=0.5, size=(n, 2))

    def run():
        pipe.reset()
        pipe.run(U)

    t_run = best(run, 7)
    per_step_run = t_run / n

    k = 20_000
    Us = U[:k].copy()
    out = np.empty(len(pipe.actuator_names))

    def steps():
        pipe.reset()
        s = pipe.step
        for u in Us:
            s(u)

    def steps_out():
        pipe.reset()
        s = pipe.step
        for u in Us:
            s(u, out)

    t_step = best(steps, 7) / k
    t_step_out = best(steps_out, 7) / k

    # an empty Python loop over the same rows, to separate the loop's own cost
    def loop():
        for u in Us:
            pass

    t_loop = best(loop, 7) / k

    # The same synergies as a Python source, and as the built-in, both onto the Xu hand itself
    # (identity mapping), so that the difference is the source alone.
    synhand.register_synergy("bench-numpy-pca", NumpyPca)
    pysrc = synhand.Pipeline(synhand.Config.parse(
        '[source]\nhand = "xu-prosthetic"\n[synergy]\nmethod = "bench-numpy-pca"\n'))
    builtin = synhand.Pipeline(synhand.Config.shipped("xu-identity"))
    m = 20_000

    def run_py():
        pysrc.reset()
        pysrc.run(U[:m])

    def run_builtin():
        builtin.reset()
        builtin.run(U[:m])

    t_py = best(run_py, 5) / m
    t_builtin = best(run_builtin, 5) / m
    pysrc.reset()
    builtin.reset()
    assert np.allclose(pysrc.run(U[:100]), builtin.run(U[:100]), atol=1e-12)

    figures = {
        "run_steps_per_s": {"value": n / t_run, "inputs": n, "config": "demo (Xu PCA -> Allegro, joint to joint)", "goal": ">= 1e6"},
        "run_us_per_step": per_step_run * 1e6,
        "step_call_us": {"value": t_step * 1e6, "with_out": t_step_out * 1e6, "python_loop_us": t_loop * 1e6},
        "step_overhead_us": {"value": (t_step - per_step_run - t_loop) * 1e6,
                              "with_out": (t_step_out - per_step_run - t_loop) * 1e6,
                              "goal": "<= 2", "note": "step call - per-step time inside run - the loop's own cost"},
        "python_source_us_per_step": {"value": t_py * 1e6, "builtin_us": t_builtin * 1e6,
                                       "over_builtin": (t_py - t_builtin) * 1e6,
                                       "source": "the demo's PCA as numpy (mean + S @ u), identity onto the Xu hand"},
    }
    if as_json:
        print(json.dumps(figures, indent=2))
        return
    print(f"Pipeline.run, {n} inputs (demo: Xu PCA -> Allegro, joint to joint): "
          f"{n / t_run / 1e6:.2f} M steps/s ({per_step_run * 1e9:.0f} ns per step)   goal >= 1 M steps/s")
    print(f"Pipeline.step from Python: {t_step * 1e6:.2f} us per call ({t_step_out * 1e6:.2f} us with out=); "
          f"overhead over the step {figures['step_overhead_us']['value']:.2f} us "
          f"({figures['step_overhead_us']['with_out']:.2f} us with out=)   goal <= 2 us")
    print(f"Python synergy source (numpy mean + S @ u, identity onto the Xu hand): {t_py * 1e6:.2f} us per step, "
          f"{(t_py - t_builtin) * 1e6:.2f} us over the built-in PCA ({t_builtin * 1e9:.0f} ns)")


if __name__ == "__main__":
    main()

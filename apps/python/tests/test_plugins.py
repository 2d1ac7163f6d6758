"""Synergy sources and mappings written in Python, used from TOML configs."""

import numpy as np
import pytest

import synhand


class Linear(synhand.SynergySource):
    """A fixed linear basis on any hand (for the tests)."""

    def __init__(self, params, hand):
        super().__init__(params, hand)
        n = hand.n_actuators
        k = int(params.get("k", 2))
        rng = np.random.default_rng(int(params["seed"]))
        self.S = rng.normal(scale=0.3, size=(n, k))
        lim = hand.limits
        self.mean = (lim[:, 0] + lim[:, 1]) / 2
        self.input_names = [f"s{i + 1}" for i in range(k)]
        self.synergy_matrix_is_constant = True
        self.calls = 0

    def decode(self, u):
        self.calls += 1
        return self.mean + self.S @ u

    def synergy_matrix(self, z):
        return self.S

    def encode(self, q):
        return np.linalg.lstsq(self.S, q - self.mean, rcond=None)[0]


CONFIG = """
[source]
hand = "allegro"
[synergy]
method = "py-linear"
seed = 3
k = 3
[mapping]
method = "{mapping}"
"""


@pytest.fixture(autouse=True)
def registered():
    synhand.register_synergy("py-linear", Linear)
    yield
    synhand.unregister("py-linear")


def test_python_source_drives_the_pipeline_like_numpy():
    pipe = synhand.Pipeline(synhand.Config.parse(CONFIG.format(mapping="identity")))
    assert pipe.method == "py-linear" and pipe.input_names == ["s1", "s2", "s3"]
    ref = Linear({"seed": 3, "k": 3}, synhand.hand("allegro"))
    lim = pipe.limits
    U = np.random.default_rng(0).normal(size=(50, 3))
    got = pipe.run(U)
    # the same source evaluated in numpy, row by row, clamped as the pipeline clamps
    want = np.clip(np.stack([ref.decode(u) for u in U]), lim[:, 0], lim[:, 1])
    assert np.array_equal(got, want)
    assert np.allclose(got, np.clip(ref.mean + U @ ref.S.T, lim[:, 0], lim[:, 1]), atol=1e-12)
    assert "py-linear" in synhand.plugins()["synergy_methods"]
    assert synhand.registered()["synergy_methods"] == ["py-linear"]


def test_python_source_under_the_virtual_sphere():
    # The virtual sphere needs S_h: the Python synergy_matrix is what it gets.
    cfg = (
        '[source]\nhand = "paradigmatic"\n[synergy]\nmethod = "py-linear"\nseed = 3\nk = 3\n'
        '[target]\nhand = "allegro"\n[mapping]\nmethod = "virtual-sphere"\n'
        '[pipeline]\ninitial_target = "midpoint"\n'
    )
    pipe = synhand.Pipeline(synhand.Config.parse(cfg))
    c = pipe.run(np.linspace([0, 0, 0], [0.5, 0.2, -0.3], 30))
    assert c.shape == (30, 16) and np.all(np.isfinite(c))
    assert not np.allclose(c[-1], c[0])


def test_python_errors_become_step_errors_and_nan_is_refused():
    class Faulty(Linear):
        def decode(self, u):
            if u[0] > 1:
                raise RuntimeError("too far")
            if u[0] < -1:
                return np.full(self.hand.n_actuators, np.nan)
            if u[1] > 1:
                return np.zeros(3)
            return super().decode(u)

    synhand.register_synergy("py-faulty", Faulty)
    try:
        pipe = synhand.Pipeline(synhand.Config.parse(CONFIG.format(mapping="identity").replace("py-linear", "py-faulty")))
        ok = pipe.step([0.1, 0.1, 0.1]).copy()
        with pytest.raises(synhand.StepError, match="py-faulty.*RuntimeError: too far"):
            pipe.step([2.0, 0, 0])
        with pytest.raises(synhand.StepError, match="non-finite"):
            pipe.step([-2.0, 0, 0])
        with pytest.raises(synhand.StepError, match="length 3, expected 16"):
            pipe.step([0.0, 2.0, 0])
        assert np.array_equal(pipe.step([0.1, 0.1, 0.1]), ok)
    finally:
        synhand.unregister("py-faulty")


def test_building_errors_name_the_section():
    class NoNames(synhand.SynergySource):
        pass

    synhand.register_synergy("py-nonames", NoNames)
    try:
        with pytest.raises(synhand.ConfigError, match="py-nonames.*input_names"):
            synhand.Pipeline(synhand.Config.parse(CONFIG.format(mapping="identity").replace("py-linear", "py-nonames")))
        with pytest.raises(synhand.ConfigError, match="KeyError"):
            synhand.Pipeline(synhand.Config.parse(CONFIG.format(mapping="identity").replace("seed = 3\n", "")))
    finally:
        synhand.unregister("py-nonames")
    with pytest.raises(ValueError, match="built-in"):
        synhand.register_synergy("pca", Linear)


def test_python_mapping():
    @synhand.mapping("py-mirror")
    class Mirror(synhand.MappingStrategy):
        """Target = the source posture scaled (same hand)."""

        def __init__(self, params, source_hand, target_hand):
            super().__init__(params, source_hand, target_hand)
            self.gain = params.get("gain", 1.0)
            self.seen = []

        def map(self, motion):
            self.seen.append(motion.dt)
            return self.gain * motion.posture

    try:
        cfg = CONFIG.format(mapping="py-mirror") + "gain = 0.5\n"
        pipe = synhand.Pipeline(synhand.Config.parse(cfg))
        ref = Linear({"seed": 3, "k": 3}, synhand.hand("allegro"))
        lim = pipe.limits
        u = np.array([0.2, -0.1, 0.4])
        assert np.array_equal(pipe.step(u), np.clip(0.5 * (ref.mean + ref.S @ u), lim[:, 0], lim[:, 1]))
    finally:
        synhand.unregister("py-mirror")


def test_threads_and_reentry_neither_deadlock():
    import threading

    pipe = synhand.Pipeline(synhand.Config.parse(CONFIG.format(mapping="identity")))
    U = np.random.default_rng(2).normal(size=(3000, 3))
    names = []

    def reader():
        for _ in range(200):
            names.append(pipe.input_names)

    t = threading.Thread(target=reader)
    t.start()
    out = pipe.run(U)  # the GIL is released; the Python source takes it back per step
    t.join(timeout=60)
    assert not t.is_alive() and len(names) == 200 and out.shape == (3000, 16)

    class CallsBack(Linear):
        def decode(self, u):
            holder["pipe"].input_names  # the pipeline that is stepping this source
            return super().decode(u)

    holder = {}
    synhand.register_synergy("py-callsback", CallsBack)
    try:
        holder["pipe"] = p = synhand.Pipeline(
            synhand.Config.parse(CONFIG.format(mapping="identity").replace("py-linear", "py-callsback")))
        with pytest.raises(synhand.StepError, match="cannot call back"):
            p.run(np.zeros((2, 3)))
    finally:
        synhand.unregister("py-callsback")

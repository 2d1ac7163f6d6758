"""synhand: device-independent synergy control of robot hands, from Python.

Grasps and motions are written in a few *synergies* and mapped at run time onto whatever hand a
config names. The API mirrors the Rust library:

- ``Config.load(path)`` / ``Config.parse(text)``: a config (errors name the file, line and field);
- ``Pipeline(config)``: ``step(u)`` and ``run(U)`` with numpy in and out, ``reset()``, names and
  limits;
- ``hand(name_or_urdf)``: a hand's kinematics, Jacobians, reference points, limits, couplings;
- ``fit_pca`` / ``fit_gplvm`` / ``load_model``: synergy models fitted from numpy arrays, with eta
  and xi, saved and loaded;
- ``play(program, config)``, ``grasps(config)``, ``fidelity(config)``: offline programs and reports;
- ``Sender`` / ``Monitor``: the runtime (a node's input, command, state and status services);
- ``SynergySource`` / ``MappingStrategy``: base classes for plugins written in Python, registered
  with ``register_synergy`` / ``register_mapping`` (or the ``@synergy`` / ``@mapping``
  decorators) and then named in a TOML config like a built-in.

Units are SI: radians, metres, seconds.
"""

from ._synhand import (  # noqa: F401
    __version__,
    SynhandError,
    ConfigError,
    StepError,
    HandError,
    SynergyError,
    NodeError,
    Config,
    Hand,
    Pipeline,
    SynergyModel,
    Motion,
    Sender,
    Monitor,
    hand,
    plugins,
    fit_pca,
    fit_gplvm,
    load_model,
    synergy_source,
    play,
    grasps,
    fidelity,
    register_synergy,
    register_mapping,
    unregister,
    registered,
    shipped_configs,
)
from .plugin import SynergySource, MappingStrategy, synergy, mapping  # noqa: F401


def send(config, inputs, rate_hz=None, wait=10.0):
    """Publishes each row of ``inputs`` to ``config``'s running node, at ``rate_hz`` (default:
    the config's ``[pipeline] rate_hz``); returns the last sequence number sent."""
    import time

    import numpy as np

    cfg = config if isinstance(config, Config) else Config.load(config)
    rows = np.atleast_2d(np.asarray(inputs, dtype=np.float64))
    sender = Sender(cfg, wait=wait)
    period = 1.0 / rate_hz if rate_hz else Pipeline(cfg).dt
    seq = 0
    t0 = time.perf_counter()
    for i, u in enumerate(rows):
        seq = sender.send(u)
        delay = t0 + (i + 1) * period - time.perf_counter()
        if delay > 0:
            time.sleep(delay)
    return seq


__all__ = [n for n in dir() if not n.startswith("_")]

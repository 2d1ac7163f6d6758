"""Base classes for synergy sources and mapping strategies written in Python.

A plugin is a class registered under a name; a config then names it like a built-in::

    import numpy as np
    import synhand

    @synhand.synergy("two-knobs")
    class TwoKnobs(synhand.SynergySource):
        '''Two hand-made synergies on any hand.'''
        def __init__(self, params, hand):
            super().__init__(params, hand)
            n = hand.n_actuators
            self.input_names = ["open", "spread"]
            lo, hi = hand.limits[:, 0], hand.limits[:, 1]
            self.mean = (lo + hi) / 2
            self.S = np.stack([(hi - lo) / 2 * params.get("gain", 1.0), np.zeros(n)], axis=1)
            self.synergy_matrix_is_constant = True
        def decode(self, u):
            return self.mean + self.S @ u
        def synergy_matrix(self, z):
            return self.S

    # config: [synergy] method = "two-knobs"   gain = 0.5

Each call crosses from Rust into Python and allocates numpy arrays, so a Python plugin costs
microseconds per step where a built-in costs well under one (``apps/python/bench.py`` measures
it); the command it produces is checked (finite, clamped into the target's limits) like any
other.
"""

import numpy as np

from . import _synhand


class SynergySource:
    """A synergy source: inputs ``u`` -> the posture of the hand the synergies live on.

    Set in ``__init__``:

    - ``input_names`` (required): one name per input component;
    - ``synergy_dim``: the synergy coordinates' dimension (default ``len(input_names)``);
    - ``input_kind``: ``"synergy-coordinates"`` (default; then ``z = u``), ``"grasp-parameters"``,
      ``"object-features"``, ``"emg-sample"``, ``"keypoints"`` or ``"glove-sample"`` (then
      ``decode`` returns ``(z, posture)``);
    - ``input_ranges``: ``[(lo, hi), ...]``; inputs outside are refused before ``decode``;
    - ``synergy_matrix_is_constant``: ``True`` for linear sources (S computed once).

    ``params`` is the config section's keys (all but ``method``) as a dict, ``hand`` the
    source hand (``synhand.Hand``).
    """

    input_kind = "synergy-coordinates"
    synergy_matrix_is_constant = False
    input_ranges = None

    def __init__(self, params, hand):
        self.params = params
        self.hand = hand

    def decode(self, u):
        """The posture (actuator values, radians) for input ``u``; or ``(z, posture)``."""
        raise NotImplementedError

    def encode(self, posture):
        """The synergy coordinates that best explain ``posture`` (optional)."""
        raise NotImplementedError

    def synergy_matrix(self, z):
        """``S = dq/dz`` at ``z``, ``(posture_dim, synergy_dim)``. By default central finite
        differences of ``decode`` (for sources whose input is ``z``)."""
        if self.input_kind != "synergy-coordinates":
            raise NotImplementedError("synergy_matrix: define it for this input kind")
        z = np.asarray(z, dtype=np.float64)
        h = 1e-6
        cols = []
        for i in range(z.size):
            e = np.zeros_like(z)
            e[i] = h
            cols.append((np.asarray(self.decode(z + e)) - np.asarray(self.decode(z - e))) / (2 * h))
        return np.stack(cols, axis=1)

    def reset(self):
        """Back to the initial state (stateful sources)."""


class MappingStrategy:
    """A mapping: the source hand's motion -> the target hand's posture (actuator values).

    ``map(motion)`` gets a ``synhand.Motion`` (``posture``, ``velocity``, ``z``, ``z_velocity``,
    ``synergy_matrix`` (when ``needs_synergy_matrix``), ``dt``) and returns the target posture;
    the pipeline clamps it into the target's limits and refuses non-finite values.
    """

    needs_synergy_matrix = False

    def __init__(self, params, source_hand, target_hand):
        self.params = params
        self.source_hand = source_hand
        self.target_hand = target_hand

    def reset(self, source_posture, target_posture):
        """Called before the first step with the first source posture and the target's start."""

    def map(self, motion):
        raise NotImplementedError

    def commanded(self, command):
        """What was actually commanded after clamping (for incremental strategies)."""


def synergy(name, description=None):
    """Class decorator: ``register_synergy(name, cls)``."""

    def deco(cls):
        _synhand.register_synergy(name, cls, description)
        return cls

    return deco


def mapping(name, description=None):
    """Class decorator: ``register_mapping(name, cls)``."""

    def deco(cls):
        _synhand.register_mapping(name, cls, description)
        return cls

    return deco

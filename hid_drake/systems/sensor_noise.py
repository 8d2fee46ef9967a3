"""The noise machinery shared by the simulated sensors (`sensors`, `imu`).

Every noisy sensor is a `SampledNoiseSystem`: a ``noise seed`` numeric parameter and a
sample counter k in its discrete state; the noise of sample k is drawn from a
counter-based generator (`standard_normal_samples`: the Philox4x64-10 blocks of counters
(j + 1, k, stream, 0) under the seed, numpy's `Philox(key=seed, counter=[0, k, stream, 0])`
stream, turned into normal numbers by Box-Muller in the compiled core), so a reading is a pure function of (seed, k, input, stored
sample).  `quantize` / `Quantizer` round to a resolution; the ``check_*`` helpers validate
config values with errors that name the field.
"""

import math

import numpy as np
from pydrake.systems.framework import BasicVector, EventStatus, LeafSystem

from hid_drake import _core

__all__ = [
    "MAX_SEED",
    "NOISE_STREAMS",
    "UPDATE_KINDS",
    "check_nonnegative",
    "check_vector",
    "check_seed",
    "standard_normal_samples",
    "quantize",
    "Quantizer",
    "sensor_update_kind",
    "SampledNoiseSystem",
]

MAX_SEED = 2 ** 53  # seeds are held exactly in a double parameter
# One independent noise stream per sensor kind (the Philox counter's third word).
NOISE_STREAMS = {"joint_encoders": 1, "imu": 2, "foot_force_torque": 3, "load_cells": 4, "imu_gyro_bias_walk": 5}


def check_nonnegative(value, what: str) -> None:
    if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
        raise ValueError(f"{what} must be a finite number >= 0, got {value!r}")


def check_vector(value, n: int, what: str) -> np.ndarray:
    arr = np.asarray(value, dtype=float).reshape(-1)
    if arr.shape != (n,) or not np.all(np.isfinite(arr)):
        raise ValueError(f"{what} must be {n} finite numbers, got {value!r}")
    return arr


def check_seed(seed) -> int:
    if isinstance(seed, float) and seed.is_integer():
        seed = int(seed)
    if not isinstance(seed, (int, np.integer)) or isinstance(seed, bool) or not 0 <= seed < MAX_SEED:
        raise ValueError(f"noise seed must be an integer in [0, 2^53), got {seed!r}")
    return int(seed)


# ------------------------------------------------------------------------------ noise

def standard_normal_samples(seed: int, stream: int, sample_index: int, size: int) -> np.ndarray:
    """``size`` standard normal numbers for sample ``sample_index`` of noise ``stream``.

    Counter-based: block j of the Philox4x64-10 cipher keyed by ``seed`` encrypts the
    counter (j + 1, sample_index, stream, 0) (the raw words of numpy's
    ``Philox(key=seed, counter=[0, sample_index, stream, 0])``); each block's four words
    give four normal numbers by the Box-Muller transform.  Only the lowest counter word
    advances within a draw, so samples and streams never overlap and each draw is a pure
    function of its arguments.  Computed in the compiled core (numpy's generator costs
    about 45 us to construct per draw; this, under 1 us).
    """
    out = np.empty(int(size))
    _core.standard_normals(int(seed), int(stream), int(sample_index), out)
    return out


def quantize(x: np.ndarray, resolution: np.ndarray) -> np.ndarray:
    """resolution * round(x / resolution) per channel; channels with resolution 0 unchanged."""
    x = np.asarray(x, dtype=float)
    return Quantizer(np.broadcast_to(np.asarray(resolution, dtype=float), x.shape))(x)


class Quantizer:
    """`quantize` with a fixed per-channel resolution (the mask is worked out once)."""

    def __init__(self, resolution: np.ndarray):
        self._resolution = np.array(resolution, dtype=float)
        self._mask = self._resolution > 0
        self._all = bool(self._mask.all())
        self._none = not self._mask.any()
        self._masked_resolution = self._resolution[self._mask]

    def __call__(self, x: np.ndarray) -> np.ndarray:
        if self._none:
            return np.array(x, dtype=float)
        if self._all:
            return self._resolution * np.round(x / self._resolution)
        out = np.array(x, dtype=float)
        out[self._mask] = self._masked_resolution * np.round(out[self._mask] / self._masked_resolution)
        return out


UPDATE_KINDS = ("discrete", "unrestricted")


def sensor_update_kind(plant) -> str:
    """The update stage in which a sensor sampling ``plant`` must advance its sample:
    "unrestricted" for a discrete plant with sampled output ports (Drake's default: its step
    is an unrestricted update, so the discrete updates at t_k already see x_{k+1}),
    "discrete" otherwise (a discrete plant without sampled ports steps in the discrete
    stage; a continuous plant does not step)."""
    return "unrestricted" if plant.time_step() > 0 and plant.has_sampled_output_ports() else "discrete"


class SampledNoiseSystem(LeafSystem):
    """Base of the noisy sensors: a ``noise seed`` parameter and a sample counter.

    State: the index k of the sample the outputs show now (0 at the start).  A periodic
    update every ``sample_period`` (hook ``_store_sample``, then k <- k + 1) runs in the
    same stage as the plant's step (``update_kind``, see `sensor_update_kind`), so the
    reading that a consumer's discrete update sees, the reading a logger sees afterwards
    and the sample a stateful sensor stores are the same sample of the same plant state.
    """

    def __init__(self, sample_period: float, seed: int, stream: int, update_kind: str = "discrete"):
        super().__init__()
        if not (math.isfinite(sample_period) and sample_period > 0):
            raise ValueError(f"sample_period must be > 0, got {sample_period}")
        if update_kind not in UPDATE_KINDS:
            raise ValueError(f"update_kind must be one of {UPDATE_KINDS}, got {update_kind!r}")
        self._sample_period = float(sample_period)
        self._stream = int(stream)
        self._update_kind = update_kind
        self._seed_index = self.DeclareNumericParameter(BasicVector([float(check_seed(seed))]))
        self._counter_index = self.DeclareDiscreteState(1)
        # Offset 0, as the plant's and the controller's updates (the same event times k T).
        if update_kind == "discrete":
            self.DeclarePeriodicDiscreteUpdateEvent(self._sample_period, 0.0, self._on_discrete_sample)
        else:
            self.DeclarePeriodicUnrestrictedUpdateEvent(self._sample_period, 0.0, self._on_unrestricted_sample)

    @property
    def sample_period(self) -> float:
        return self._sample_period

    @property
    def noise_stream(self) -> int:
        return self._stream

    @property
    def update_kind(self) -> str:
        return self._update_kind

    def noise_seed(self, context) -> int:
        return int(context.get_numeric_parameter(self._seed_index).GetAtIndex(0))

    def set_noise_seed(self, context, seed: int) -> None:
        """Set this system's noise seed in ``context`` (its own context)."""
        context.get_mutable_numeric_parameter(self._seed_index).SetAtIndex(0, float(check_seed(seed)))

    def sample_index(self, context) -> int:
        """The index k of the sample the outputs show (the counter in the state)."""
        return int(context.get_discrete_state(self._counter_index).GetAtIndex(0))

    def _reading_prerequisites(self) -> set:
        """A reading depends on the inputs, the state (sample counter) and the seed, not on time."""
        return {self.all_input_ports_ticket(), self.xd_ticket(), self.all_parameters_ticket()}

    def _normals(self, context, size: int) -> np.ndarray:
        return standard_normal_samples(self.noise_seed(context), self._stream,
                                       self.sample_index(context), size)

    def _store_sample(self, context, discrete_values) -> None:
        """Hook: store what the sample k of ``context`` needs to keep (nothing by default)."""

    def _advance(self, context, discrete_values) -> None:
        self._store_sample(context, discrete_values)
        discrete_values.get_mutable_vector(self._counter_index).SetAtIndex(0, self.sample_index(context) + 1.0)

    def _on_discrete_sample(self, context, discrete_values):
        self._advance(context, discrete_values)
        return EventStatus.Succeeded()

    def _on_unrestricted_sample(self, context, state):
        self._advance(context, state.get_mutable_discrete_state())
        return EventStatus.Succeeded()

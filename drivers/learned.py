"""A trained stable-baselines3 policy (PPO or SAC) as a lane-keeping :class:`Driver`.

``LearnedDriver(path)`` loads a policy saved by ``aerohandling train`` (or
``aerohandling.drivers.training.train``) on the CPU and steers with its deterministic action. It is
not privileged: it sees only the observation (``aerohandling.envs.lane_keep`` documents the
channels) and the public ``info`` keys. The observation scaling is part of the policy
(``ObservationScaler``), so there are no normalisation statistics to load beside the ``.zip``.

Without a path it loads the shipped policy, ``drivers/policies/lane_keep_ppo.zip``
(reproduce command and figures in ``drivers/policies/README.md``); the first version, which
keeps the lane on the straight only, stays loadable as ``V1_POLICY``.

Inference runs in a compiled kernel straight from the SB3 weights (``backend='numba'``, the
default where the network is a plain MLP: ``PolicyNet``), a few us per step; the torch path
of SB3's deterministic ``predict`` stays as ``backend='torch'`` (the reference: the two agree
to <= 1e-6, ``tests/test_learned_inference.py``). A policy file is read once per process
(cached by path, size and modification time), not once per driver.
"""

from __future__ import annotations

import contextlib
import importlib
import math
import sys
import warnings
import zipfile
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numba
import numpy as np

import aerohandling.core.numba_setup  # noqa: F401  (cache dir before the kernel below)

POLICY_DIR = Path(__file__).resolve().parent / "policies"
DEFAULT_POLICY = POLICY_DIR / "lane_keep_ppo.zip"
# the first shipped policy (straight-line lane keeping only), kept loadable: the teacher of
# the current one near the lane centre (drivers/policies/README.md)
V1_POLICY = POLICY_DIR / "lane_keep_ppo_v1.zip"
META_KEY = "aerohandling_meta"  # same as aerohandling.drivers.training.META_KEY

# replaced at load time: schedules are only needed to continue training, and a pickled
# schedule from another version must not stop a policy from loading
_CUSTOM_OBJECTS = {
    "learning_rate": 0.0,
    "lr_schedule": lambda _: 0.0,
    "clip_range": lambda _: 0.0,
    "clip_range_vf": None,
}


# module paths of policies saved before the single import root (0.1.0): pickled classes name
# e.g. ``drivers.rl_components.ObservationScaler``
LEGACY_MODULES = {
    "drivers": "aerohandling.drivers",
    "drivers.rl_components": "aerohandling.drivers.rl_components",
    "drivers.training": "aerohandling.drivers.training",
}


@contextlib.contextmanager
def legacy_module_paths() -> Iterator[None]:
    """While active, the pre-0.1.0 module paths of :data:`LEGACY_MODULES` import as their
    ``aerohandling.*`` modules, so that older policy files unpickle. Names that another
    package already owns are left alone."""
    added = []
    for old, new in LEGACY_MODULES.items():
        if old not in sys.modules:
            sys.modules[old] = importlib.import_module(new)
            added.append(old)
    try:
        yield
    finally:
        for old in added:
            sys.modules.pop(old, None)


def _policy_algo(data: dict[str, Any]) -> str:
    meta = data.get(META_KEY) or {}
    if meta.get("algo") in ("ppo", "sac"):
        return str(meta["algo"])
    cls = data.get("policy_class")
    name = getattr(cls, "__name__", str(cls))
    if "SAC" in name:
        return "sac"
    if "ActorCritic" in name:
        return "ppo"
    raise ValueError(f"cannot tell the algorithm of policy class {name!r} (PPO or SAC)")


BACKENDS = ("auto", "numba", "torch")
_ACT_LINEAR, _ACT_TANH, _ACT_RELU = 0, 1, 2


@numba.njit(cache=True)
def _mlp_actions(obs, p32, p64, ints, out):
    """Deterministic actions of a packed :class:`PolicyNet` for observations ``obs`` (N,
    n_obs) float32 into ``out`` (N,) float32; returns the first row with a non-finite
    observation (-1: none). Each row is computed on its own in a fixed order (no BLAS), so
    row i does not depend on N or on the other rows: a batch equals single calls bit for bit.

    Like the torch network, every stored value (scaled observation, pre-activation,
    activation) is a float32; each dot product is accumulated in float64 in input order
    and then rounded once, so the kernel is within torch's own float32 rounding of SB3's
    result.

    ``p32`` (2, n_obs): observation offset and 1/scale (float32, as the torch scaler);
    ``p64``: per layer the weights transposed (in, out) row-major then the biases, then
    [low, high] of the action space; ``ints``: [symlog, n_layers, squash, width_0 ..
    width_L, activation_1 .. activation_L]."""
    n, n_obs = obs.shape
    symlog, n_layers, squash = ints[0], ints[1], ints[2]
    widths = ints[3 : 4 + n_layers]
    acts = ints[4 + n_layers : 4 + 2 * n_layers]
    wmax = 0
    for w in widths:
        wmax = max(wmax, w)
    a = np.empty(wmax)
    b = np.empty(wmax)
    low, high = p64[p64.shape[0] - 2], p64[p64.shape[0] - 1]
    bad = -1
    for i in range(n):
        for k in range(n_obs):
            v = obs[i, k]
            if not math.isfinite(v):
                if bad < 0:
                    bad = i
                v = np.float32(0.0)
            x = (v - p32[0, k]) * p32[1, k]  # float32, as ObservationScaler
            xd = np.float64(x)
            if symlog:
                xd = np.float64(np.float32(math.copysign(math.log1p(abs(xd)), xd)))
            a[k] = xd
        pos = 0
        for layer in range(n_layers):
            n_in, n_out = widths[layer], widths[layer + 1]
            bias = pos + n_in * n_out
            # b[j] = bias[j] + sum_k W[j, k] a[k], k ascending for every j; four units at a
            # time in independent accumulators (no sum is reordered: bitwise the plain loop)
            j = 0
            while j + 4 <= n_out:
                s0, s1 = p64[bias + j], p64[bias + j + 1]
                s2, s3 = p64[bias + j + 2], p64[bias + j + 3]
                for k in range(n_in):
                    ak = a[k]
                    r = pos + k * n_out + j
                    s0 += p64[r] * ak
                    s1 += p64[r + 1] * ak
                    s2 += p64[r + 2] * ak
                    s3 += p64[r + 3] * ak
                b[j], b[j + 1], b[j + 2], b[j + 3] = s0, s1, s2, s3
                j += 4
            while j < n_out:
                s0 = p64[bias + j]
                for k in range(n_in):
                    s0 += p64[pos + k * n_out + j] * a[k]
                b[j] = s0
                j += 1
            code = acts[layer]
            for j in range(n_out):
                z = np.float64(np.float32(b[j]))
                if code == 1:
                    z = np.float64(np.float32(math.tanh(z)))
                elif code == 2:
                    z = max(z, 0.0)
                a[j] = z
            pos = bias + n_out
        u = a[0]
        if squash:  # tanh-squashed Gaussian: mode tanh(mean), unscaled to the action space
            u = low + 0.5 * (np.float64(np.float32(math.tanh(u))) + 1.0) * (high - low)
        else:  # SB3's predict clips to the action space
            u = min(max(u, low), high)
        out[i] = np.float32(min(max(u, -1.0), 1.0))
    return bad


@dataclass(frozen=True)
class PolicyNet:
    """The deterministic actor of an SB3 policy as packed arrays for :func:`_mlp_actions`:
    observation scaler (offset, 1/scale, symlog), dense layers with tanh/ReLU activations,
    the action head and the action squashing (tanh then unscale: SAC) or clipping (PPO)."""

    p32: np.ndarray
    p64: np.ndarray
    ints: np.ndarray

    @classmethod
    def from_policy(cls, policy: Any, algo: str) -> PolicyNet:
        """Extract the actor of an SB3 ``ActorCriticPolicy`` (PPO) or ``SACPolicy``; raises
        ValueError naming the part this kernel does not replicate."""
        import torch as th
        from stable_baselines3.common.distributions import (
            DiagGaussianDistribution,
            SquashedDiagGaussianDistribution,
        )
        from stable_baselines3.common.torch_layers import FlattenExtractor

        from .rl_components import ObservationScaler

        if algo == "ppo":
            fe = policy.features_extractor if policy.share_features_extractor else (
                policy.pi_features_extractor
            )  # fmt: skip
            body, head = policy.mlp_extractor.policy_net, policy.action_net
            dist = policy.action_dist
        else:
            actor = policy.actor
            if getattr(actor, "use_sde", False):
                raise ValueError("gSDE actor")
            fe, body, head = actor.features_extractor, actor.latent_pi, actor.mu
            dist = actor.action_dist
        if isinstance(dist, SquashedDiagGaussianDistribution):
            squash = True
        elif type(dist) is DiagGaussianDistribution and not policy.squash_output:
            squash = False
        else:
            raise ValueError(f"action distribution {type(dist).__name__}")
        n_obs = int(policy.observation_space.shape[0])
        if isinstance(fe, ObservationScaler):
            off = fe.offset.detach().cpu().numpy().astype(np.float32)
            inv = fe.inv_scale.detach().cpu().numpy().astype(np.float32)
            symlog = bool(fe.symlog)
        elif isinstance(fe, FlattenExtractor):
            off, inv, symlog = np.zeros(n_obs, np.float32), np.ones(n_obs, np.float32), False
        else:
            raise ValueError(f"features extractor {type(fe).__name__}")
        layers: list[tuple[th.nn.Linear, int]] = []
        for m in [*body, head]:
            if isinstance(m, th.nn.Linear):
                layers.append((m, _ACT_LINEAR))
            elif isinstance(m, th.nn.Tanh | th.nn.ReLU) and layers and layers[-1][1] == 0:
                layers[-1] = (layers[-1][0], _ACT_TANH if isinstance(m, th.nn.Tanh) else _ACT_RELU)
            else:
                raise ValueError(f"layer {type(m).__name__}")
        if layers[-1][1] != _ACT_LINEAR or layers[-1][0].out_features != 1:
            raise ValueError("action head (one linear output expected)")
        widths = [n_obs] + [lin.out_features for lin, _ in layers]
        if any(lin.in_features != w for (lin, _), w in zip(layers, widths, strict=False)):
            raise ValueError("layer widths")
        parts = []
        for lin, _ in layers:
            # transposed (in, out): the kernel's inner loop runs over the output units
            parts.append(lin.weight.detach().cpu().numpy().astype(np.float64).T.ravel())
            parts.append(lin.bias.detach().cpu().numpy().astype(np.float64))
        space = policy.action_space
        parts.append(np.array([float(space.low[0]), float(space.high[0])]))
        ints = [int(symlog), len(layers), int(squash), *widths, *(c for _, c in layers)]
        return cls(
            np.ascontiguousarray(np.stack([off, inv])),
            np.ascontiguousarray(np.concatenate(parts)),
            np.asarray(ints, dtype=np.int64),
        )

    def actions(self, obs: np.ndarray, out: np.ndarray) -> int:
        """Actions of ``obs`` (N, n_obs) float32 into ``out`` (N,) float32 (see
        :func:`_mlp_actions`); returns the first row with a non-finite entry, -1 if none."""
        return _mlp_actions(obs, self.p32, self.p64, self.ints, out)


@dataclass(frozen=True)
class _Loaded:
    policy: Any
    algo: str
    meta: dict[str, Any]
    n_obs: int
    net: PolicyNet | None
    why_torch: str  # why the kernel does not replicate this policy ("" when it does)


# one entry per policy file and version: a worker loads each policy once, not once per run
_CACHE: dict[tuple[str, int, int, int, int], _Loaded] = {}


def _load(path: Path) -> _Loaded:
    st = path.stat()
    # inode and ctime too: a file replaced with its old mtime kept (cp -p, rsync -t) is new
    key = (str(path.resolve()), st.st_size, st.st_mtime_ns, st.st_ino, st.st_ctime_ns)
    hit = _CACHE.get(key)
    if hit is not None:
        return hit
    from stable_baselines3 import PPO, SAC
    from stable_baselines3.common.save_util import load_from_zip_file

    try:
        with legacy_module_paths():
            data, _, _ = load_from_zip_file(path, device="cpu", print_system_info=False)
    except Exception as err:  # a zip that is not an SB3 save
        raise ValueError(
            f"LearnedDriver: cannot read {str(path)!r} as a stable-baselines3 policy: {err}"
        ) from None
    if not data or "observation_space" not in data:
        raise ValueError(f"LearnedDriver: {str(path)!r} has no stable-baselines3 policy data")
    algo = _policy_algo(data)
    cls = {"ppo": PPO, "sac": SAC}[algo]
    with warnings.catch_warnings(), legacy_module_paths():
        warnings.simplefilter("ignore")  # SB3 warns about the replaced schedules
        model = cls.load(path, device="cpu", custom_objects=_CUSTOM_OBJECTS)
    policy = model.policy
    policy.set_training_mode(False)
    space = model.observation_space
    if space is None or len(space.shape) != 1:
        raise ValueError(f"LearnedDriver: expected a flat Box observation space, got {space}")
    act = model.action_space
    if act is None or tuple(act.shape) != (1,):
        raise ValueError(f"LearnedDriver: expected a (1,) action space, got {act}")
    try:
        net, why = PolicyNet.from_policy(policy, algo), ""
    except ValueError as e:
        net, why = None, str(e)
    meta = dict(getattr(model, META_KEY, None) or {})
    loaded = _Loaded(policy, algo, meta, int(space.shape[0]), net, why)
    _CACHE[key] = loaded
    return loaded


class LearnedDriver:
    """Deterministic action of a saved SB3 policy (see the module docstring).

    ``strict``: at ``reset`` the environment's ``action_mode``, ``action_scale`` and ``dt``
    must equal those the policy was trained with (ValueError otherwise); with
    ``strict=False`` a mismatch only warns. A different speed always only warns.

    ``backend``: 'numba' (the compiled MLP kernel on a copy of the weights, see
    :meth:`refresh_weights`; ValueError for a policy it does not
    replicate, e.g. a gSDE actor or another activation), 'torch' (SB3's ``_predict``, the
    reference) or 'auto' (numba where it replicates the policy, torch otherwise).
    Implements the batch driver protocol: :meth:`act_batch` row i equals :meth:`act` on that
    row bit for bit.
    """

    privileged = False

    def __init__(
        self,
        path: str | Path | None = None,
        name: str = "learned",
        strict: bool = True,
        backend: Literal["auto", "numba", "torch"] = "auto",
    ) -> None:
        self.path = Path(DEFAULT_POLICY if path is None else path)
        self.name = name
        self.strict = bool(strict)
        if backend not in BACKENDS:
            raise ValueError(f"LearnedDriver: backend must be one of {list(BACKENDS)}, "
                             f"got {backend!r}")  # fmt: skip
        if not self.path.is_file():
            hint = (
                (
                    " (the shipped policy; reproduce it with the command in "
                    "drivers/policies/README.md)"
                )
                if path is None
                else ""
            )
            raise FileNotFoundError(f"LearnedDriver: no policy file {str(self.path)!r}{hint}")
        if not zipfile.is_zipfile(self.path):
            raise ValueError(
                f"LearnedDriver: {str(self.path)!r} is not a stable-baselines3 policy (.zip)"
            )
        loaded = _load(self.path)
        self.algo = loaded.algo
        self.policy = loaded.policy
        self.meta: dict[str, Any] = dict(loaded.meta)
        self.n_obs = loaded.n_obs
        self.observation_names: list[str] = list(self.meta.get("observation_names", []))
        if backend == "numba" and loaded.net is None:
            raise ValueError(
                f"LearnedDriver {self.path.name}: backend 'numba' does not replicate this "
                f"policy ({loaded.why_torch}); use backend='torch' or 'auto'"
            )
        self.net = None if backend == "torch" else loaded.net
        self.backend = "numba" if self.net is not None else "torch"

    def refresh_weights(self) -> None:
        """Re-read the kernel's weights from ``self.policy`` after changing it in place (the
        kernel works on a copy taken at load). ``self.policy`` is shared by every driver of
        the same file in the process: change a ``copy.deepcopy`` of the driver."""
        if self.net is not None:
            self.net = PolicyNet.from_policy(self.policy, self.algo)

    # -- Driver protocol ----------------------------------------------------------------------
    def reset(self, info: dict[str, Any], seed: int | None = None) -> None:
        problems = []
        for key in ("action_mode", "action_scale", "dt"):
            want, got = self.meta.get(key), info.get(key)
            if want is None or got is None:
                continue
            same = want == got if isinstance(want, str) else np.isclose(float(want), float(got))
            if not same:
                problems.append(f"{key} {got!r} (trained with {want!r})")
        if problems:
            msg = f"LearnedDriver {self.path.name}: environment has " + ", ".join(problems)
            if self.strict:
                raise ValueError(msg)
            warnings.warn(msg, stacklevel=2)
        want, got = self.meta.get("speed"), info.get("speed")
        if want is not None and got is not None and not np.isclose(float(want), float(got)):
            warnings.warn(
                f"LearnedDriver {self.path.name}: speed {float(got):.3g} m/s, trained "
                f"at {float(want):.3g} m/s",
                stacklevel=2,
            )

    def _shape_error(self, shape: tuple[int, ...]) -> ValueError:
        names = f" ({', '.join(self.observation_names)})" if self.observation_names else ""
        return ValueError(
            f"LearnedDriver {self.path.name}: observation of shape {shape}, "
            f"the policy expects ({self.n_obs},){names}; drive it with the "
            "environment options it was trained with (preview_distances)"
        )

    def act(self, observation: np.ndarray, info: dict[str, Any] | None = None) -> np.ndarray:
        # contiguous float32: the kernel's one compiled signature (no copy when it already is)
        obs = np.ascontiguousarray(observation, dtype=np.float32)
        if obs.shape != (self.n_obs,):
            raise self._shape_error(obs.shape)
        if self.net is None:
            return self._act_torch(obs[None])[0]
        out = np.empty(1, dtype=np.float32)
        if self.net.actions(obs.reshape(1, -1), out) >= 0:
            raise ValueError(f"LearnedDriver: non-finite observation {obs}")
        return out

    def _act_torch(self, obs: np.ndarray) -> np.ndarray:
        """SB3's deterministic ``_predict`` (the reference path): (N, n_obs) -> (N, 1)."""
        import torch as th

        if not np.isfinite(obs).all():
            bad = obs[~np.isfinite(obs).all(axis=1)][0]
            raise ValueError(f"LearnedDriver: non-finite observation {bad}")
        with th.no_grad():
            a = self.policy._predict(th.as_tensor(obs), deterministic=True)
        a = a.cpu().numpy().reshape(-1, 1).astype(np.float64)
        if getattr(self.policy, "squash_output", False):
            a = self.policy.unscale_action(a)
        else:  # as SB3's predict
            a = np.clip(a, self.policy.action_space.low, self.policy.action_space.high)
        return np.clip(a, -1.0, 1.0).astype(np.float32)

    # -- batch driver protocol ------------------------------------------------------------------
    def reset_batch(self, infos: Sequence[dict[str, Any]], seeds: Sequence[int]) -> None:
        """:meth:`reset` for each car (the policy keeps no per-car state)."""
        if len(infos) != len(seeds):
            raise ValueError(f"LearnedDriver.reset_batch: {len(infos)} infos but "
                             f"{len(seeds)} seeds")  # fmt: skip
        for info, seed in zip(infos, seeds, strict=True):
            self.reset(info, seed)

    def act_batch(
        self,
        observations: np.ndarray,
        infos: Sequence[dict[str, Any]] | None = None,
        active: np.ndarray | None = None,
    ) -> np.ndarray:
        """Actions (N, 1) float32 for observations (N, n_obs); row i is bitwise equal to
        :meth:`act` on row i alone (numba backend: fixed-order loops per row; torch backend:
        one ``_predict`` per row, since torch's batched kernels round differently from its
        single-row ones). ``active`` is accepted and ignored: the policy keeps no per-car
        state, and a finished car's row is not used."""
        obs = np.ascontiguousarray(observations, dtype=np.float32)
        if obs.ndim != 2 or obs.shape[1] != self.n_obs:
            raise self._shape_error(obs.shape)
        if self.net is None:
            if obs.shape[0] == 0:
                return np.empty((0, 1), dtype=np.float32)
            return np.concatenate([self._act_torch(obs[i : i + 1]) for i in range(len(obs))])
        out = np.empty(obs.shape[0], dtype=np.float32)
        bad = self.net.actions(obs, out)
        if bad >= 0:
            raise ValueError(
                f"LearnedDriver: non-finite observation of car {bad}: {obs[bad].tolist()}"
            )
        return out[:, None]

    def __repr__(self) -> str:
        return f"LearnedDriver({str(self.path)!r}, algo={self.algo!r}, backend={self.backend!r})"

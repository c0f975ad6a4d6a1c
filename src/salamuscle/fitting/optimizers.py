"""Ask/tell optimisers over the unit box [0, 1]^D that minimise a cost.

Two kinds share one small protocol (`Optimizer`): a hand-written particle swarm
(`ParticleSwarm`, name "pso") and a wrapper of pycma's `CMAEvolutionStrategy` (`CMAES`, name
"cmaes"). The caller maps the unit box onto its own parameter ranges, asks for a population of
points, evaluates them (a simulation that blew up reports +inf; NaN is read as +inf) and tells the
costs back::

    opt = make_optimizer("pso", dimension=8, population=200, seed=3)
    for _ in range(iterations):
        x = opt.ask()                        # (population, dimension), all in [0, 1]
        opt.tell(x, cost_of(x))              # cost (population,)
        store(opt.checkpoint())              # bytes: the complete state, RNG included
    opt = restore(stored_bytes)              # resumes bit for bit, in any process

Determinism: for a given seed the sequence of asks, `best_x` and `best_cost` depends on nothing
else (not on the global numpy RNG, the process or the platform's thread count), and an
optimiser restored from a checkpoint continues exactly as the uninterrupted run would.

`ask` is idempotent until the next `tell`: asking twice returns the same points, so a checkpoint
taken between an ask and its tell resumes with the same batch. `tell` must be given exactly the
points of the last `ask`.

Checkpoint format: a kind tag line (``pso`` or ``cmaes``) and the payload. A swarm's payload is a
one-line JSON header (version, hyperparameters, the numpy `Generator`'s bit-generator state)
followed by an `np.savez` archive of its arrays, read back with ``allow_pickle=False``. A CMA-ES
payload is a pickle of the wrapper's state, pycma's `CMAEvolutionStrategy` included (pickling is
how pycma documents checkpointing); unpickling can execute code, so `restore` must only be given
checkpoints from our own store, which are trusted.
"""

from __future__ import annotations

import io
import json
import math
import numbers
import pickle
import warnings
import zipfile
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any, Protocol, runtime_checkable

import numpy as np

from salamuscle.base import validation
from salamuscle.base.errors import InputError

__all__ = [
    "CMAES",
    "KINDS",
    "Optimizer",
    "ParticleSwarm",
    "make_optimizer",
    "restore",
]

KINDS = ("pso", "cmaes")
TOPOLOGIES = ("global", "ring")

# Clerc & Kennedy's constriction coefficients, written as inertia-weight PSO.
DEFAULT_INERTIA = 0.7298
DEFAULT_COGNITIVE = 1.49618
DEFAULT_SOCIAL = 1.49618
DEFAULT_MAX_VELOCITY = 0.2
DEFAULT_SIGMA0 = 0.3

# A batch with no finite cost is told to pycma as this value (ranks are all pycma uses).
ALL_FAILED_PENALTY = 1e30

_PSO_FORMAT = 1
_CMAES_FORMAT = 1


@runtime_checkable
class Optimizer(Protocol):
    """What the fitting loop needs from an optimiser over [0, 1]^dimension (minimising)."""

    name: str
    dimension: int
    population: int

    def ask(self) -> np.ndarray:
        """The points to evaluate next, (population, dimension), every value in [0, 1]."""
        ...

    def tell(self, x: np.ndarray, cost: np.ndarray) -> None:
        """The costs (population,) of the points of the last `ask`; +inf or NaN for failures."""
        ...

    @property
    def best_x(self) -> np.ndarray:
        """The best point told so far (dimension,)."""
        ...

    @property
    def best_cost(self) -> float:
        """The cost of `best_x`, +inf until a finite cost has been told."""
        ...

    def checkpoint(self) -> bytes:
        """The complete state, RNG included, for `restore`."""
        ...


# --------------------------------------------------------------------------- argument checks


def _integer(name: str, value: Any, low: int, why: str = "") -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < low:
        raise InputError(f"{name} must be an integer >= {low}{why}, got {value!r}.")
    return int(value)


def _real(name: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise InputError(f"{name} must be a number, got {value!r}.")
    return float(validation.finite(name, value))


def _costs(cost: Any, population: int) -> np.ndarray:
    """The told costs as a float array (population,), NaN replaced by +inf."""
    try:
        arr = np.array(cost, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"cost must be an array of numbers, got {cost!r}.") from None
    if arr.shape != (population,):
        raise InputError(
            f"cost must have shape ({population},), one value per asked point, "
            f"got shape {arr.shape}."
        )
    arr[np.isnan(arr)] = np.inf
    if (arr == -np.inf).any():
        raise InputError("cost must not be -inf (failures are +inf or NaN), got -inf.")
    return arr


def _check_told_x(x: Any, asked: np.ndarray | None) -> None:
    if asked is None:
        raise InputError(
            "tell was called without a preceding ask; call ask() and tell its points once."
        )
    arr = np.asarray(x)
    if arr.shape != asked.shape:
        raise InputError(
            f"tell's x must be the points of the last ask, shape {asked.shape}, "
            f"got shape {arr.shape}."
        )
    if not np.array_equal(arr, asked):
        raise InputError("tell's x must be the points of the last ask, got different values.")


def _unknown_options(kind: str, options: dict[str, Any], allowed: tuple[str, ...]) -> None:
    extra = sorted(set(options) - set(allowed))
    if extra:
        raise InputError(
            f"option {extra[0]!r} is not known to the {kind} optimizer; "
            f"allowed are {', '.join(allowed)}."
        )


def _track_best(
    x: np.ndarray, cost: np.ndarray, best_x: np.ndarray, best_cost: float, first: bool
) -> tuple[np.ndarray, float]:
    """Strictly better replaces; the very first tell always sets a point (even at +inf)."""
    i = int(np.argmin(cost))
    if first or cost[i] < best_cost:
        return x[i].copy(), float(cost[i])
    return best_x, best_cost


# --------------------------------------------------------------------------- particle swarm


class ParticleSwarm:
    """Synchronous particle swarm over [0, 1]^dimension (inertia-weight form).

    `ask` returns the current positions. `tell` replaces each personal best by a strictly
    better cost, finds each particle's neighbourhood best (``"global"``: the swarm's best;
    ``"ring"``: the best of itself and particles i-1, i+1 mod population), then moves::

        v = inertia v + cognitive r1 (pbest - x) + social r2 (nbest - x),  r1, r2 ~ U[0, 1)

    drawn per particle and dimension, clips each velocity component to +-max_velocity and sets
    x += v. A coordinate that leaves [0, 1] is put on the bound it crossed and its velocity
    component is zeroed (an absorbing wall). Initial positions are uniform in the box and
    initial velocities uniform in [-max_velocity, max_velocity] / 2.
    """

    name = "pso"

    def __init__(
        self,
        dimension: int,
        population: int = 200,
        seed: int = 0,
        *,
        topology: str = "global",
        inertia: float = DEFAULT_INERTIA,
        cognitive: float = DEFAULT_COGNITIVE,
        social: float = DEFAULT_SOCIAL,
        max_velocity: float | np.ndarray = DEFAULT_MAX_VELOCITY,
    ) -> None:
        self.dimension = _integer("dimension", dimension, 1)
        if topology not in TOPOLOGIES:
            raise InputError(f"topology must be one of {', '.join(TOPOLOGIES)}, got {topology!r}.")
        self.topology = str(topology)
        low = 3 if self.topology == "ring" else 2
        why = " for the ring topology" if self.topology == "ring" else " for a swarm"
        self.population = _integer("population", population, low, why)
        self.seed = _integer("seed", seed, 0)
        self.inertia = _real("inertia", inertia)
        self.cognitive = float(validation.at_least("cognitive", _real("cognitive", cognitive), 0))
        self.social = float(validation.at_least("social", _real("social", social), 0))
        vmax = validation.in_closed("max_velocity", max_velocity, 0.0, 1.0)
        if vmax.shape not in ((), (1,), (self.dimension,)):
            raise InputError(
                f"max_velocity must be one number or one per dimension ({self.dimension}), "
                f"got shape {vmax.shape}."
            )
        vmax = np.broadcast_to(vmax, (self.dimension,)).astype(float)
        if (vmax <= 0).any():
            raise InputError(f"max_velocity must be > 0, got {vmax[vmax <= 0][0]:g}.")
        self.max_velocity = vmax

        self._rng = np.random.Generator(np.random.PCG64(self.seed))
        shape = (self.population, self.dimension)
        self._x = self._rng.random(shape)
        self._v = (self._rng.random(shape) * 2.0 - 1.0) * (self.max_velocity / 2.0)
        self._pbest_x = self._x.copy()
        self._pbest_cost = np.full(self.population, np.inf)
        self._best_x = np.full(self.dimension, np.nan)
        self._best_cost = math.inf
        self._asked = False
        self._iterations = 0

    # -- protocol

    def ask(self) -> np.ndarray:
        self._asked = True
        return self._x.copy()

    def tell(self, x: np.ndarray, cost: np.ndarray) -> None:
        _check_told_x(x, self._x if self._asked else None)
        f = _costs(cost, self.population)
        self._best_x, self._best_cost = _track_best(
            self._x, f, self._best_x, self._best_cost, self._iterations == 0
        )
        better = f < self._pbest_cost
        self._pbest_x[better] = self._x[better]
        self._pbest_cost[better] = f[better]

        nbest = self._neighbourhood_best()
        shape = (self.population, self.dimension)
        r1 = self._rng.random(shape)
        r2 = self._rng.random(shape)
        v = (
            self.inertia * self._v
            + self.cognitive * r1 * (self._pbest_x - self._x)
            + self.social * r2 * (nbest - self._x)
        )
        np.clip(v, -self.max_velocity, self.max_velocity, out=v)
        x_new = self._x + v
        outside = (x_new < 0.0) | (x_new > 1.0)
        np.clip(x_new, 0.0, 1.0, out=x_new)
        v[outside] = 0.0
        self._x, self._v = x_new, v
        self._asked = False
        self._iterations += 1

    @property
    def best_x(self) -> np.ndarray:
        return self._best_x.copy()

    @property
    def best_cost(self) -> float:
        return self._best_cost

    @property
    def iterations(self) -> int:
        """How many batches have been told."""
        return self._iterations

    def _neighbourhood_best(self) -> np.ndarray:
        if self.topology == "global":
            return np.broadcast_to(
                self._pbest_x[int(np.argmin(self._pbest_cost))], self._pbest_x.shape
            )
        idx = np.arange(self.population)
        # Itself first, so a tie keeps the particle's own best.
        candidates = np.stack([idx, (idx - 1) % self.population, (idx + 1) % self.population])
        pick = np.argmin(self._pbest_cost[candidates], axis=0)
        return self._pbest_x[candidates[pick, idx]]

    # -- checkpoint

    def checkpoint(self) -> bytes:
        header = {
            "format": _PSO_FORMAT,
            "dimension": self.dimension,
            "population": self.population,
            "seed": self.seed,
            "topology": self.topology,
            "inertia": self.inertia,
            "cognitive": self.cognitive,
            "social": self.social,
            "best_cost": _json_float(self._best_cost),
            "asked": self._asked,
            "iterations": self._iterations,
            "rng": self._rng.bit_generator.state,
        }
        buffer = io.BytesIO()
        np.savez(
            buffer,
            max_velocity=self.max_velocity,
            x=self._x,
            v=self._v,
            pbest_x=self._pbest_x,
            pbest_cost=self._pbest_cost,
            best_x=self._best_x,
        )
        return b"pso\n" + json.dumps(header).encode() + b"\n" + buffer.getvalue()

    @classmethod
    def _from_payload(cls, payload: bytes) -> ParticleSwarm:
        line, _, archive = payload.partition(b"\n")
        try:
            header = json.loads(line)
            if header.get("format") != _PSO_FORMAT:
                raise InputError(
                    f"checkpoint format must be {_PSO_FORMAT} for a pso optimizer, "
                    f"got {header.get('format')!r}."
                )
            with np.load(io.BytesIO(archive), allow_pickle=False) as npz:
                arrays = {key: npz[key] for key in npz.files}
            opt = cls(
                header["dimension"],
                header["population"],
                header["seed"],
                topology=header["topology"],
                inertia=header["inertia"],
                cognitive=header["cognitive"],
                social=header["social"],
                max_velocity=arrays["max_velocity"],
            )
            opt._rng.bit_generator.state = header["rng"]
            shape = (opt.population, opt.dimension)
            for key, want in (
                ("x", shape),
                ("v", shape),
                ("pbest_x", shape),
                ("pbest_cost", (opt.population,)),
                ("best_x", (opt.dimension,)),
            ):
                if arrays[key].shape != want or arrays[key].dtype != np.float64:
                    raise InputError(
                        f"checkpoint array {key} must be float64 of shape {want}, "
                        f"got {arrays[key].dtype} of shape {arrays[key].shape}."
                    )
            opt._x = arrays["x"]
            opt._v = arrays["v"]
            opt._pbest_x = arrays["pbest_x"]
            opt._pbest_cost = arrays["pbest_cost"]
            opt._best_x = arrays["best_x"]
            opt._best_cost = float(header["best_cost"])
            opt._asked = bool(header["asked"])
            opt._iterations = _integer("checkpoint iterations", header["iterations"], 0)
        except InputError:
            raise
        except (
            ValueError,
            KeyError,
            TypeError,
            OSError,
            EOFError,
            AttributeError,
            zipfile.BadZipFile,
        ) as error:
            raise InputError(
                f"checkpoint is not a readable pso optimizer state ({error})."
            ) from None
        return opt


def _json_float(value: float) -> float | str:
    # JSON has no infinity; Python's json writes and reads "Infinity" but say it plainly.
    return "inf" if value == math.inf else value


# --------------------------------------------------------------------------- CMA-ES


class _StandardNormal:
    """pycma's `randn` option: N(0, 1) draws of a given shape from our own generator.

    Giving pycma its own generator (instead of the default, the global `np.random.randn`) keeps
    its samples out of reach of anyone else's use of the global RNG, and the generator pickles
    with the strategy, so a restored strategy draws what the uninterrupted one would have.
    """

    def __init__(self, seed_sequence: np.random.SeedSequence) -> None:
        self.generator = np.random.Generator(np.random.PCG64(seed_sequence))

    def __call__(self, *shape: int) -> np.ndarray:
        return self.generator.standard_normal(shape)


class CMAES:
    """pycma's `CMAEvolutionStrategy` over [0, 1]^dimension, minimising.

    Starts at ``x0`` (a point of the box; default its centre) with step size `sigma0` (in box
    widths), popsize = population and pycma's own bound handling (`BoundTransform`) for
    bounds [0, 1]; the points handed out are additionally clipped to [0, 1] (pycma is told
    the points it proposed). Non-finite costs are told to pycma as a finite penalty (the worst
    finite cost of the batch plus 1 + |worst|, or 1e30 if none is finite) while `best_x` /
    `best_cost` track the real values.

    Seeding: pycma's 'seed' option only seeds the *global* numpy RNG (and treats 0 as "seed from
    the clock"), so it is not used (set to NaN). Instead `seed` (any integer >= 0, 0 included)
    feeds a `SeedSequence` whose first child drives pycma's `randn` option and whose second
    child seeds a private legacy `RandomState`; that state is swapped into the global
    `np.random` around every call into pycma (for its few direct uses of `np.random`) and
    swapped out again, so the caller's global RNG is neither used nor disturbed. The swap is not
    thread-safe: do not drive two pycma optimisers from two threads at once.

    pycma writes no files and prints nothing (verbose -9, verb_log 0, verb_disp 0).
    """

    name = "cmaes"

    def __init__(
        self,
        dimension: int,
        population: int = 200,
        seed: int = 0,
        *,
        sigma0: float = DEFAULT_SIGMA0,
        x0: Any = None,
    ) -> None:
        import cma

        self.dimension = _integer("dimension", dimension, 1)
        self.population = _integer("population", population, 2, " for CMA-ES")
        self.seed = _integer("seed", seed, 0)
        self.sigma0 = float(validation.in_closed("sigma0", _real("sigma0", sigma0), 0.0, 1.0))
        if self.sigma0 <= 0:
            raise InputError(f"sigma0 must be > 0 (in box widths), got {self.sigma0:g}.")
        start = np.full(self.dimension, 0.5) if x0 is None else np.asarray(x0, dtype=float)
        if start.shape != (self.dimension,) or not np.all((start >= 0) & (start <= 1)):
            raise InputError(
                f"x0 must be {self.dimension} values in [0, 1] (a point of the unit box), "
                f"got shape {start.shape}."
            )

        randn_seed, global_seed = np.random.SeedSequence(self.seed).spawn(2)
        self._randn = _StandardNormal(randn_seed)
        self._global_state = np.random.RandomState(np.random.MT19937(global_seed)).get_state()
        options = {
            "popsize": self.population,
            "bounds": [0.0, 1.0],
            "seed": math.nan,
            "randn": self._randn,
            "verbose": -9,
            "verb_disp": 0,
            "verb_log": 0,
            "verb_filenameprefix": "",
            "verb_time": False,
        }
        with self._pycma_rng(), warnings.catch_warnings():
            warnings.simplefilter("ignore")
            self._es = cma.CMAEvolutionStrategy(start.tolist(), self.sigma0, options)
        self._proposed: list[np.ndarray] | None = None
        self._asked_x: np.ndarray | None = None
        self._best_x = np.full(self.dimension, np.nan)
        self._best_cost = math.inf
        self._iterations = 0

    @contextmanager
    def _pycma_rng(self) -> Iterator[None]:
        # pycma draws from the legacy global RNG in a few places; lend it our private state.
        outside = np.random.get_state()  # noqa: NPY002
        np.random.set_state(self._global_state)  # noqa: NPY002
        try:
            yield
        finally:
            self._global_state = np.random.get_state()  # noqa: NPY002
            np.random.set_state(outside)  # noqa: NPY002

    # -- protocol

    def ask(self) -> np.ndarray:
        if self._asked_x is None:
            with self._pycma_rng(), warnings.catch_warnings():
                warnings.simplefilter("ignore")
                self._proposed = self._es.ask()
            self._asked_x = np.clip(np.array(self._proposed, dtype=float), 0.0, 1.0)
        return self._asked_x.copy()

    def tell(self, x: np.ndarray, cost: np.ndarray) -> None:
        _check_told_x(x, self._asked_x)
        f = _costs(cost, self.population)
        self._best_x, self._best_cost = _track_best(
            self._asked_x, f, self._best_x, self._best_cost, self._iterations == 0
        )
        finite = np.isfinite(f)
        if finite.all():
            told = f
        else:
            if finite.any():
                worst = float(f[finite].max())
                penalty = worst + 1.0 + abs(worst)
            else:
                penalty = ALL_FAILED_PENALTY
            told = np.where(finite, f, penalty)
        with self._pycma_rng(), warnings.catch_warnings():
            warnings.simplefilter("ignore")
            self._es.tell(self._proposed, told.tolist())
        self._proposed = None
        self._asked_x = None
        self._iterations += 1

    @property
    def best_x(self) -> np.ndarray:
        return self._best_x.copy()

    @property
    def best_cost(self) -> float:
        return self._best_cost

    @property
    def iterations(self) -> int:
        """How many batches have been told."""
        return self._iterations

    @property
    def sigma(self) -> float:
        """pycma's current overall step size (box widths)."""
        return float(self._es.sigma)

    # -- checkpoint

    def checkpoint(self) -> bytes:
        state = {"format": _CMAES_FORMAT, **self.__dict__}
        return b"cmaes\n" + pickle.dumps(state, protocol=pickle.HIGHEST_PROTOCOL)

    @classmethod
    def _from_payload(cls, payload: bytes) -> CMAES:
        try:
            state = pickle.loads(payload)  # trusted: our own checkpoint store (module docstring)
        except Exception as error:
            raise InputError(
                f"checkpoint is not a readable cmaes optimizer state ({error})."
            ) from None
        if not isinstance(state, dict) or state.get("format") != _CMAES_FORMAT:
            found = state.get("format") if isinstance(state, dict) else type(state).__name__
            raise InputError(
                f"checkpoint format must be {_CMAES_FORMAT} for a cmaes optimizer, got {found!r}."
            )
        del state["format"]
        opt = cls.__new__(cls)
        opt.__dict__.update(state)
        return opt


# --------------------------------------------------------------------------- entry points

_PSO_OPTIONS = ("topology", "inertia", "cognitive", "social", "max_velocity")
_CMAES_OPTIONS = ("sigma0", "x0")


def make_optimizer(
    name: str, dimension: int, population: int = 200, seed: int = 0, **options: Any
) -> Optimizer:
    """A new optimiser of kind `name` ("pso" or "cmaes") over [0, 1]^dimension.

    Options: for "pso" topology ("global" or "ring"), inertia, cognitive, social, max_velocity
    (box widths per iteration, one number or one per dimension); for "cmaes" sigma0 (box widths)
    and x0 (the start, a point of the unit box).
    """
    if name == "pso":
        _unknown_options(name, options, _PSO_OPTIONS)
        return ParticleSwarm(dimension, population, seed, **options)
    if name == "cmaes":
        _unknown_options(name, options, _CMAES_OPTIONS)
        return CMAES(dimension, population, seed, **options)
    raise InputError(f"optimizer name must be one of {', '.join(KINDS)}, got {name!r}.")


def restore(data: bytes) -> Optimizer:
    """The optimiser a `checkpoint()` came from, of either kind, ready to continue.

    Only pass checkpoints from our own store: a CMA-ES checkpoint is a pickle (trusted data).
    """
    if not isinstance(data, bytes | bytearray | memoryview):
        raise InputError(f"checkpoint must be bytes, got {type(data).__name__}.")
    tag, newline, payload = bytes(data).partition(b"\n")
    if newline and tag == b"pso":
        return ParticleSwarm._from_payload(payload)
    if newline and tag == b"cmaes":
        return CMAES._from_payload(payload)
    raise InputError(
        f"checkpoint must start with a kind tag line ({' or '.join(KINDS)}), got {tag[:20]!r}."
    )

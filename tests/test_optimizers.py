"""Ask/tell optimisers over the unit box: benchmarks, determinism, checkpoints, bounds, errors.

Benchmarks map the unit box onto the functions' usual domains with the optimum moved off the box
centre (which is where CMA-ES starts): sphere and Rastrigin on [-5.12, 5.12]^D with the optimum
at unit coordinates 0.3, Rosenbrock on [-2, 2]^D with the optimum (1, ..., 1) at unit 0.75.
All runs are seeded, so every assertion below is deterministic; the budgets were chosen with
margin (see the comments at each test).
"""

from __future__ import annotations

import pickle
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from salamuscle.base.errors import InputError
from salamuscle.fitting.optimizers import (
    CMAES,
    Optimizer,
    ParticleSwarm,
    make_optimizer,
    restore,
)

SHIFT = 0.3  # unit coordinate of the sphere / Rastrigin optimum


def sphere(u: np.ndarray) -> np.ndarray:
    z = (u - SHIFT) * 10.24
    return np.sum(z**2, axis=1)


def rosenbrock(u: np.ndarray) -> np.ndarray:
    z = (u - 0.5) * 4.0
    return np.sum(100.0 * (z[:, 1:] - z[:, :-1] ** 2) ** 2 + (1.0 - z[:, :-1]) ** 2, axis=1)


def rastrigin(u: np.ndarray) -> np.ndarray:
    z = (u - SHIFT) * 10.24
    return 10.0 * z.shape[1] + np.sum(z**2 - 10.0 * np.cos(2.0 * np.pi * z), axis=1)


def run(opt: Optimizer, cost, iterations: int) -> list[np.ndarray]:
    """Drive `opt` for `iterations` batches; return every ask."""
    asks = []
    for _ in range(iterations):
        x = opt.ask()
        asks.append(x)
        opt.tell(x, cost(x))
    return asks


# --------------------------------------------------------------------------- benchmarks


@pytest.mark.parametrize(
    ("name", "population", "iterations", "options"),
    [
        ("pso", 30, 120, {}),  # reaches ~1e-9 for seeds 0-9
        ("pso", 30, 200, {"topology": "ring"}),  # ~1e-10
        ("cmaes", 10, 120, {}),  # ~1e-12
    ],
)
def test_sphere_5d_reaches_the_optimum(name, population, iterations, options):
    opt = make_optimizer(name, 5, population, seed=1, **options)
    run(opt, sphere, iterations)
    assert opt.best_cost < 1e-6
    np.testing.assert_allclose(opt.best_x, SHIFT, atol=1e-4)
    assert sphere(opt.best_x[None])[0] == opt.best_cost


@pytest.mark.parametrize("dimension", [2, 3])
def test_pso_rosenbrock(dimension):
    # 40 particles, 600 iterations: seeds 0-19 all end below 6e-4 (D=2 and 3).
    for seed in range(3):
        opt = make_optimizer("pso", dimension, 40, seed=seed)
        run(opt, rosenbrock, 600)
        assert opt.best_cost < 1e-3, seed


def test_pso_rosenbrock_4d_most_seeds():
    # In 4-D Rosenbrock has a local minimum (about 3.70, near (-1, 1, 1, 1)) that catches a
    # global-best swarm now and then: with 60 particles and 1500 iterations 19 of seeds 0-19
    # reach < 1e-4; seed 1 is one that is caught. Require 4 of seeds 0-4, the rest at 3.70.
    costs = []
    for seed in range(5):
        opt = make_optimizer("pso", 4, 60, seed=seed)
        run(opt, rosenbrock, 1500)
        costs.append(opt.best_cost)
    good = [c for c in costs if c < 1e-3]
    assert len(good) >= 4, costs
    assert all(c < 1e-3 or abs(c - 3.70) < 0.01 for c in costs), costs


@pytest.mark.parametrize(("dimension", "iterations"), [(2, 150), (3, 200), (4, 300)])
def test_cmaes_rosenbrock(dimension, iterations):
    # popsize 10: seeds 0-9 all end below 1e-22.
    opt = make_optimizer("cmaes", dimension, 10, seed=2)
    run(opt, rosenbrock, iterations)
    assert opt.best_cost < 1e-3
    np.testing.assert_allclose(opt.best_x, 0.75, atol=1e-3)


@pytest.mark.parametrize(("dimension", "population"), [(2, 40), (3, 60)])
def test_pso_rastrigin_finds_the_global_minimum(dimension, population):
    # 200 iterations: seeds 0-19 all reach < 1e-9 (with 40 particles in 3-D, 2 of 20 seeds
    # stop in the local minimum at 0.995, hence 60 there).
    for seed in range(5):
        opt = make_optimizer("pso", dimension, population, seed=seed)
        run(opt, rastrigin, 200)
        assert opt.best_cost < 1e-3, seed
        np.testing.assert_allclose(opt.best_x, SHIFT, atol=1e-3)


# --------------------------------------------------------------------------- determinism

KINDS = [("pso", {}), ("pso", {"topology": "ring"}), ("cmaes", {})]


@pytest.mark.parametrize(("name", "options"), KINDS)
def test_same_seed_same_run_different_seed_different_asks(name, options):
    a = make_optimizer(name, 4, 8, seed=5, **options)
    b = make_optimizer(name, 4, 8, seed=5, **options)
    asks_a = run(a, sphere, 15)
    asks_b = run(b, sphere, 15)
    assert all(np.array_equal(p, q) for p, q in zip(asks_a, asks_b, strict=True))
    assert np.array_equal(a.best_x, b.best_x) and a.best_cost == b.best_cost
    c = make_optimizer(name, 4, 8, seed=6, **options)
    assert not np.array_equal(c.ask(), make_optimizer(name, 4, 8, seed=5, **options).ask())


@pytest.mark.parametrize(("name", "options"), KINDS)
def test_global_numpy_rng_neither_used_nor_disturbed(name, options):
    # The legacy global RNG is what pycma would otherwise draw from: that is the point here.
    np.random.seed(123)  # noqa: NPY002
    a = make_optimizer(name, 3, 6, seed=0, **options)
    asks_a = run(a, sphere, 5)
    assert np.random.rand() == np.random.RandomState(123).rand()  # noqa: NPY002 (untouched)
    b = make_optimizer(name, 3, 6, seed=0, **options)
    asks_b = []
    for i in range(5):
        np.random.seed(i)  # noqa: NPY002 (someone else playing with the global RNG)
        x = b.ask()
        asks_b.append(x)
        b.tell(x, sphere(x))
    assert all(np.array_equal(p, q) for p, q in zip(asks_a, asks_b, strict=True))


def _resumed_matches_uninterrupted(name, options, k, after_ask):
    """Run k iterations, checkpoint (optionally after the next ask), restore, continue."""
    total = k + 12
    straight = make_optimizer(name, 3, 7, seed=11, **options)
    asks_straight = run(straight, sphere, total)

    first = make_optimizer(name, 3, 7, seed=11, **options)
    asks = run(first, sphere, k)
    if after_ask:
        first.ask()
    data = first.checkpoint()
    del first
    resumed = restore(data)
    assert isinstance(resumed, Optimizer)
    assert resumed.name == name
    asks += run(resumed, sphere, total - k)

    assert len(asks) == len(asks_straight)
    for i, (p, q) in enumerate(zip(asks, asks_straight, strict=True)):
        assert np.array_equal(p, q), i
    assert np.array_equal(resumed.best_x, straight.best_x)
    assert resumed.best_cost == straight.best_cost
    # And the restored optimiser checkpoints to the same state again.
    assert restore(resumed.checkpoint()).best_cost == straight.best_cost


@pytest.mark.parametrize(("name", "options"), KINDS)
@pytest.mark.parametrize("k", [0, 1, 6])
def test_checkpoint_restore_continues_bit_for_bit(name, options, k):
    _resumed_matches_uninterrupted(name, options, k, after_ask=False)


@pytest.mark.parametrize(("name", "options"), KINDS)
def test_checkpoint_between_ask_and_tell_resumes_the_same_batch(name, options):
    _resumed_matches_uninterrupted(name, options, 4, after_ask=True)


def test_restore_in_a_new_process(tmp_path):
    """The kill-and-resume contract: the continuation in a fresh interpreter is identical."""
    k, more = 5, 6
    expected = {}
    for name in ("pso", "cmaes"):
        straight = make_optimizer(name, 3, 6, seed=4)
        asks = run(straight, sphere, k + more)
        expected[name] = (np.array(asks[k:]), straight.best_x, straight.best_cost)
        first = make_optimizer(name, 3, 6, seed=4)
        run(first, sphere, k)
        (tmp_path / f"{name}.ckpt").write_bytes(first.checkpoint())
    script = textwrap.dedent(
        f"""
        import pathlib
        import numpy as np
        from salamuscle.fitting.optimizers import restore
        np.random.seed(999)
        folder = pathlib.Path({str(tmp_path)!r})
        for name in ("pso", "cmaes"):
            opt = restore((folder / (name + ".ckpt")).read_bytes())
            asks = []
            for _ in range({more}):
                x = opt.ask()
                asks.append(x)
                opt.tell(x, np.sum(((x - {SHIFT}) * 10.24) ** 2, axis=1))
            np.savez(folder / (name + ".npz"), asks=np.array(asks), best_x=opt.best_x,
                     best_cost=opt.best_cost)
        """
    )
    subprocess.run([sys.executable, "-c", script], check=True, cwd=tmp_path, timeout=120)
    for name, (asks, best_x, best_cost) in expected.items():
        with np.load(tmp_path / f"{name}.npz") as got:
            assert np.array_equal(got["asks"], asks), name
            assert np.array_equal(got["best_x"], best_x), name
            assert float(got["best_cost"]) == best_cost, name
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "cmaes.ckpt",
        "cmaes.npz",
        "pso.ckpt",
        "pso.npz",
    ]


def test_pso_checkpoint_is_not_a_pickle():
    data = make_optimizer("pso", 2, 4).checkpoint()
    tag, header, _ = data.split(b"\n", 2)
    assert tag == b"pso"
    assert b'"topology": "global"' in header
    with pytest.raises(pickle.UnpicklingError):
        pickle.loads(data)


# --------------------------------------------------------------------------- bounds


@pytest.mark.parametrize(
    ("name", "options"),
    [*KINDS, ("pso", {"max_velocity": 1.0, "inertia": 1.2}), ("cmaes", {"sigma0": 1.0})],
)
@pytest.mark.parametrize("corner", [0.0, 1.0])
def test_every_ask_lies_in_the_box(name, options, corner):
    # A linear cost drives everything into a corner of the box.
    opt = make_optimizer(name, 4, 12, seed=3, **options)
    sign = 1.0 if corner == 0.0 else -1.0
    for _ in range(60):
        x = opt.ask()
        assert x.shape == (12, 4)
        assert np.all((x >= 0.0) & (x <= 1.0))
        opt.tell(x, sign * np.sum(x, axis=1))
    np.testing.assert_allclose(opt.best_x, corner, atol=1e-3)


def test_pso_update_rule_by_hand():
    """One step against the documented rule: constriction velocity, clip, absorbing wall."""
    opt = ParticleSwarm(3, 5, seed=8, inertia=0.9, cognitive=2.0, social=2.0, max_velocity=0.5)
    rng = np.random.Generator(np.random.PCG64())
    rng.bit_generator.state = opt._rng.bit_generator.state
    x = opt.ask()
    v0 = opt._v.copy()
    cost = sphere(x)
    opt.tell(x, cost)
    best = x[np.argmin(cost)]
    r1, r2 = rng.random((5, 3)), rng.random((5, 3))
    v = np.clip(0.9 * v0 + 2.0 * r1 * (x - x) + 2.0 * r2 * (best - x), -0.5, 0.5)
    x_new = x + v
    outside = (x_new < 0) | (x_new > 1)
    v[outside] = 0.0
    assert np.array_equal(opt.ask(), np.clip(x_new, 0.0, 1.0))
    assert np.array_equal(opt._v, v)
    assert np.array_equal(opt.best_x, best) and opt.best_cost == cost.min()


def test_pso_ring_neighbourhood():
    opt = ParticleSwarm(1, 6, topology="ring")
    opt._pbest_x = np.arange(6.0)[:, None] / 10
    opt._pbest_cost = np.array([5.0, 1.0, 4.0, 4.0, 0.5, 3.0])
    # particle i sees i-1, i, i+1 (mod 6); ties keep its own.
    np.testing.assert_array_equal(opt._neighbourhood_best()[:, 0], [0.1, 0.1, 0.1, 0.4, 0.4, 0.4])
    opt._pbest_cost = np.array([2.0, 2.0, 2.0, 2.0, 2.0, 2.0])
    np.testing.assert_array_equal(opt._neighbourhood_best()[:, 0], opt._pbest_x[:, 0])


# --------------------------------------------------------------------------- failed evaluations


@pytest.mark.parametrize(
    ("name", "population", "iterations"), [("pso", 30, 200), ("cmaes", 12, 200)]
)
def test_inf_and_nan_costs_are_tolerated(name, population, iterations):
    def failing(u):
        cost = sphere(u)
        cost[0::4] = np.inf  # half the batch "blew up"
        cost[2::4] = np.nan
        return cost

    opt = make_optimizer(name, 5, population, seed=0)
    run(opt, failing, iterations)
    assert opt.best_cost < 1e-6
    np.testing.assert_allclose(opt.best_x, SHIFT, atol=1e-3)


@pytest.mark.parametrize(("name", "options"), KINDS)
def test_an_all_failed_batch_then_recovery(name, options):
    opt = make_optimizer(name, 2, 6, seed=0, **options)
    x = opt.ask()
    opt.tell(x, np.full(6, np.nan))
    assert opt.best_cost == np.inf
    assert np.array_equal(opt.best_x, x[0])  # a real point, even though it failed
    x = opt.ask()
    assert np.all(np.isfinite(x))
    cost = sphere(x)
    opt.tell(x, cost)
    assert opt.best_cost == cost.min()
    assert np.array_equal(opt.best_x, x[np.argmin(cost)])


# --------------------------------------------------------------------------- pycma housekeeping


def test_cmaes_is_silent_and_writes_no_files(tmp_path, monkeypatch, capfd):
    monkeypatch.chdir(tmp_path)
    opt = make_optimizer("cmaes", 3, 6, seed=0)
    run(opt, sphere, 5)
    opt = restore(opt.checkpoint())
    run(opt, lambda u: np.full(len(u), np.inf), 5)  # flat fitness: pycma would warn
    assert list(tmp_path.iterdir()) == []
    out, err = capfd.readouterr()
    assert out == "" and err == ""


def test_cmaes_seed_zero_is_a_real_seed():
    a, b = CMAES(3, 6, seed=0), CMAES(3, 6, seed=0)
    assert np.array_equal(a.ask(), b.ask())


def test_ask_is_idempotent_and_returns_copies():
    for name, _ in KINDS[::2]:
        opt = make_optimizer(name, 2, 4)
        x = opt.ask()
        x[:] = 0.123
        y = opt.ask()
        assert not np.array_equal(x, y)
        assert np.array_equal(y, opt.ask())


# --------------------------------------------------------------------------- bad arguments


@pytest.mark.parametrize(
    ("args", "options", "match"),
    [
        (("nelder-mead", 3), {}, "optimizer name must be one of pso, cmaes, got 'nelder-mead'"),
        (("pso", 0), {}, "dimension must be an integer >= 1, got 0"),
        (("pso", 2.5), {}, "dimension must be an integer >= 1, got 2.5"),
        (("cmaes", True), {}, "dimension must be an integer >= 1, got True"),
        (("pso", 3, 1), {}, "population must be an integer >= 2 for a swarm, got 1"),
        (("pso", 3, 2), {"topology": "ring"}, "population must be an integer >= 3 for the ring"),
        (("cmaes", 3, 1), {}, "population must be an integer >= 2 for CMA-ES, got 1"),
        (("pso", 3, 10, -1), {}, "seed must be an integer >= 0, got -1"),
        (("cmaes", 3, 10, 1.5), {}, "seed must be an integer >= 0, got 1.5"),
        (("pso", 3), {"topology": "star"}, "topology must be one of global, ring, got 'star'"),
        (("pso", 3), {"inertia": float("nan")}, "inertia must be finite, got nan"),
        (("pso", 3), {"inertia": "0.7"}, "inertia must be a number, got '0.7'"),
        (("pso", 3), {"cognitive": -1.0}, "cognitive must be >= 0, got -1"),
        (("pso", 3), {"social": float("inf")}, "social must be finite"),
        (("pso", 3), {"max_velocity": 0.0}, "max_velocity must be > 0, got 0"),
        (("pso", 3), {"max_velocity": 1.5}, r"max_velocity must lie in \[0, 1\], got 1.5"),
        (("pso", 3), {"max_velocity": [0.1, 0.2]}, "one per dimension \\(3\\), got shape \\(2,\\)"),
        (("cmaes", 3), {"sigma0": 0.0}, "sigma0 must be > 0"),
        (("cmaes", 3), {"sigma0": 2.0}, r"sigma0 must lie in \[0, 1\], got 2"),
        (("cmaes", 3), {"topology": "ring"}, "option 'topology' is not known to the cmaes"),
        (("pso", 3), {"sigma0": 0.3}, "option 'sigma0' is not known to the pso optimizer"),
    ],
)
def test_bad_construction_arguments(args, options, match):
    with pytest.raises(InputError, match=match):
        make_optimizer(*args, **options)


def test_input_error_is_a_value_error():
    with pytest.raises(ValueError):
        make_optimizer("pso", 0)


@pytest.mark.parametrize(("name", "options"), KINDS[::2])
def test_bad_tell_calls(name, options):
    opt = make_optimizer(name, 2, 4, seed=0, **options)
    with pytest.raises(InputError, match="tell was called without a preceding ask"):
        opt.tell(np.zeros((4, 2)), np.zeros(4))
    x = opt.ask()
    with pytest.raises(InputError, match=r"points of the last ask, shape \(4, 2\), got shape"):
        opt.tell(x[:3], np.zeros(3))
    with pytest.raises(InputError, match="points of the last ask, got different values"):
        opt.tell(np.clip(x + 0.01, 0, 1), np.zeros(4))
    with pytest.raises(InputError, match=r"cost must have shape \(4,\)"):
        opt.tell(x, np.zeros(5))
    with pytest.raises(InputError, match="cost must not be -inf"):
        opt.tell(x, np.array([0.0, -np.inf, 0.0, 0.0]))
    with pytest.raises(InputError, match="cost must be an array of numbers"):
        opt.tell(x, ["a", "b", "c", "d"])
    opt.tell(x, sphere(x))  # the failed calls changed nothing
    with pytest.raises(InputError, match="tell was called without a preceding ask"):
        opt.tell(x, sphere(x))


@pytest.mark.parametrize(
    ("data", "match"),
    [
        (b"", "checkpoint must start with a kind tag line"),
        (b"nelder-mead\n{}", "checkpoint must start with a kind tag line"),
        ("pso\n{}", "checkpoint must be bytes, got str"),
        (b"pso\nnot json\n", "checkpoint is not a readable pso optimizer state"),
        (b'pso\n{"format": 99}\n', "checkpoint format must be 1 for a pso optimizer, got 99"),
        (b"cmaes\ngarbage", "checkpoint is not a readable cmaes optimizer state"),
        (b"cmaes\n" + pickle.dumps([1, 2]), "checkpoint format must be 1 for a cmaes"),
    ],
)
def test_bad_checkpoints(data, match):
    with pytest.raises(InputError, match=match):
        restore(data)


def test_truncated_pso_checkpoint():
    data = make_optimizer("pso", 2, 4).checkpoint()
    with pytest.raises(InputError, match="checkpoint is not a readable pso optimizer state"):
        restore(data[:-40])

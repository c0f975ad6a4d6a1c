"""Where a swarm's evaluations run: in this process (one engine call, the engine's own
threads over the particles), or spread over a Dask cluster in chunks of whole SIMD blocks.

The engine computes every particle in its own SIMD lane, independently of the others, so
cutting the swarm into chunks changes no particle's result: the Dask path returns exactly
what the local one does.
"""

from __future__ import annotations

import numpy as np

from salamuscle.base.errors import InputError
from salamuscle.engine import BLOCK
from salamuscle.fitting.objective import Evaluation, Objective


class LocalExecutor:
    """Evaluate the whole swarm in one engine call here."""

    description = "local"

    def evaluate(self, objective: Objective, unit: np.ndarray) -> Evaluation:
        return objective.evaluate(unit)

    def close(self) -> None:
        pass


def _evaluate_chunk(objective: Objective, unit: np.ndarray) -> Evaluation:
    return objective.evaluate(unit)


class DaskExecutor:
    """Evaluate chunks of the swarm on the workers of the Dask scheduler at ``address``
    (``tcp://host:8786``), or on a ``client`` given directly (tests: a LocalCluster's)."""

    def __init__(self, address: str | None = None, client=None) -> None:
        try:
            from dask.distributed import Client
        except ImportError:  # pragma: no cover - dask is a dependency
            raise InputError("--scheduler needs dask[distributed] installed.") from None
        if client is None:
            try:
                client = Client(address, timeout="20s")
            except OSError as exc:
                raise InputError(f"cannot reach the Dask scheduler at {address}: {exc}.") from None
        self.client = client
        self._owned = address is not None
        self.description = f"dask {client.scheduler.address}"

    def evaluate(self, objective: Objective, unit: np.ndarray) -> Evaluation:
        workers = max(1, sum(self.client.nthreads().values()))
        blocks = -(-unit.shape[0] // BLOCK)
        per_chunk = BLOCK * max(1, -(-blocks // workers))
        chunks = [unit[i : i + per_chunk] for i in range(0, unit.shape[0], per_chunk)]
        # The objective travels inside each task (a few kB), not scattered ahead: scattered
        # data lives only on the workers that hold it, so a worker lost mid-iteration (or
        # during the scatter) would take it along, while a task that carries its inputs is
        # simply run again on a worker that is left.
        futures = self.client.map(_evaluate_chunk, [objective] * len(chunks), chunks, pure=False)
        parts = self.client.gather(futures)
        return Evaluation(
            *(
                None
                if getattr(parts[0], f) is None
                else np.concatenate([getattr(p, f) for p in parts])
                for f in Evaluation.__dataclass_fields__
            )
        )

    def close(self) -> None:
        if self._owned:
            self.client.close()

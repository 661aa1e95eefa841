"""The progress bar of a run: a ``Progress`` callback of the run loop
(:data:`mcepm.sim.run_loop.Progress`), shown by ``mcepm run`` and :func:`mcepm.run`.

It lives with the simulation, not in the notebook API (``api/runs.py`` defined it before
2026-12-24), so that the CLI and the API both take it from the package below them.
"""

from __future__ import annotations

from typing import Any

from mcepm.sim.parameters import RunParameters, yield_strain_multiple


class StrainProgress:
    """A tqdm bar of the run's strain in nominal yield strains, with avalanches, events and
    sub-steps: a ``Progress`` callback of the run loop (``mcepm run`` and :func:`mcepm.run` show
    it).

    The bar opens at the run loop's first report (every 200 steps and at the end of the run), so
    an input or output check that refuses the run before any work ends in its one line of error,
    with no empty bar before it. Call :meth:`close` when the run ends.

    Parameters
    ----------
    parameters : RunParameters
        The run's parameters; the bar's unit is their nominal yield strain
        in its own geometry (:func:`mcepm.sim.parameters.yield_strain_multiple`) and its total
        ``loading.strain_max`` in that unit.
    disable : bool, optional
        No output (the callback still works). Default False.
    """

    def __init__(self, parameters: RunParameters, *, disable: bool = False):
        self._eps_y = yield_strain_multiple(parameters)
        self._total = round(parameters.loading.strain_max / self._eps_y, 3)
        self._disable = disable
        self._bar: Any = None  # a tqdm bar once the run has taken its first step

    def _open(self):
        from tqdm import tqdm

        self._bar = tqdm(
            total=self._total,
            unit="eps_y",
            disable=self._disable,
            bar_format="{l_bar}{bar}| {n:.2f}/{total:.2f} eps_y [{elapsed}<{remaining}{postfix}]",
        )
        return self._bar

    def __call__(self, state, recorder) -> None:
        """Move the bar to ``state.strain`` (in nominal yield strains) and show the avalanche
        count, the event count and the sub-step of ``state`` (a
        :class:`~mcepm.sim.model.ModelState`); ``recorder`` is not read. Opens the bar on the
        first call."""
        bar = self._bar if self._bar is not None else self._open()
        bar.update(round(state.strain / self._eps_y, 3) - bar.n)
        bar.set_postfix(
            avalanches=state.avalanche,
            events=int(state.event_count.sum()),
            substeps=state.substep,
            refresh=False,
        )

    def close(self) -> None:
        """Close the bar (nothing to do if it never opened)."""
        if self._bar is not None:
            self._bar.close()


__all__ = ["StrainProgress"]

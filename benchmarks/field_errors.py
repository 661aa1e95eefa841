"""The far-field benchmarks' shared measures: an exact response column and the relative RMS error
of a field against another on rings of target distances (``bench_biaxial_kernel.py``,
``bench_coarse_far_field.py``)."""

from __future__ import annotations

import numpy as np

#: Rings of target distances, in mesh spacings.
RINGS = ((12.0, 24.0), (24.0, 48.0))


def response_column(model, element: int) -> np.ndarray:
    """The finite-element response ``(n_modes, 3, n_el)`` of a unit eigenstrain of each mode on
    ``element`` (one exact solve)."""
    response = model.response
    n_el = model.mesh.n_el
    out = np.empty((response.modes.shape[0], 3 * n_el), dtype=np.float32)
    response.compute_column(element, out)
    return out.reshape(-1, 3, n_el).astype(float)


def ring_errors(reference, field, r, h: float, *, relative_to: str = "reference") -> list[float]:
    """Relative RMS error of ``field`` against ``reference`` (both ``(n_modes, 3, m)``, targets at
    distances ``r`` ``(m,)``) on each ring of :data:`RINGS`, relative to the RMS of
    ``relative_to`` (``"reference"`` or ``"field"``) there; NaN where a ring holds no target."""
    if relative_to not in ("reference", "field"):
        raise ValueError(f"relative_to must be 'reference' or 'field', got {relative_to!r}")
    out = []
    for low, high in RINGS:
        ring = (r >= low * h) & (r < high * h)
        if not ring.any():
            out.append(float("nan"))
            continue
        error = reference[..., ring] - field[..., ring]
        scale = (reference if relative_to == "reference" else field)[..., ring]
        out.append(float(np.sqrt(np.mean(error**2) / np.mean(scale**2))))
    return out

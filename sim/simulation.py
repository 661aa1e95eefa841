"""Run a simulation to an HDF5 file, with periodic checkpoints and bit-identical resume.

``run_simulation(parameters, out)`` writes ``out`` (status "complete") when the run reaches
``strain_max``. While it runs, a checkpoint ``<out stem>.checkpoint.h5`` is rewritten atomically
every ``output.checkpoint_seconds``; it is removed when the run completes. ``resume=True`` continues
from that checkpoint (it must have been made with the same parameters): the final file is then
bit-identical, in every dataset, to an uninterrupted run with the same seed (only the provenance
time stamp differs). The named backends' near fields are kept beside it
(``<out stem>.near_fields.h5``, extended at every checkpoint) so that a resume does not solve for
them again (speed only: a reloaded near field has its bits). Every file is written atomically
(:mod:`mcepm.common.atomic`): a full disk is an OSError naming the file, the last good checkpoint
stays, and temporary files that a killed run left beside ``out`` are removed when the next run of
``out`` starts. Random numbers come from
``numpy.random.default_rng([seed, 1])``; the mesh from ``default_rng([seed, 0])``.
"""

from __future__ import annotations

import hashlib
import json
import warnings
from pathlib import Path

import numpy as np

from mcepm.common.atomic import check_writable, move_aside, remove_stale_temporaries
from mcepm.sim.model import build_model
from mcepm.sim.parameters import RunParameters
from mcepm.sim.preparation import prepare
from mcepm.sim.records import RunRecorder
from mcepm.sim.run_file import FORMAT_VERSION, read_run, restore_generator, write_run
from mcepm.sim.run_loop import Checkpoint, Progress, advance


def checkpoint_path(out: str | Path) -> Path:
    """The checkpoint file that belongs to output ``out``."""
    out = Path(out)
    return out.with_name(f"{out.stem}.checkpoint.h5")


def near_fields_path(out: str | Path) -> Path:
    """The file beside the checkpoint that keeps a named backend's near fields for a resume."""
    out = Path(out)
    return out.with_name(f"{out.stem}.near_fields.h5")


def _restore_near_fields(model, path: Path, key: str) -> None:
    """Reload the near fields a checkpointed run had computed (speed only: a near field has the
    same bits whether solved again or reloaded); an unreadable or foreign file is moved aside."""
    try:
        model.near_field.load_computed(path, key)
    except (OSError, ValueError, KeyError) as error:
        moved = move_aside(path)
        warnings.warn(
            f"{path}: near fields not reloaded ({error}); moved to {moved.name}, they are "
            "solved for again",
            stacklevel=3,
        )


def check_run_output(out: str | Path, *, name: str = "out") -> Path:
    """The checks :func:`run_simulation` makes of its output before any work: ``out`` ends in
    ``.h5`` and can be written (:func:`~mcepm.common.atomic.check_writable`); ValueError naming
    ``name`` (a caller's own spelling of the option, e.g. ``"--out"``) otherwise."""
    out = Path(out)
    if out.suffix != ".h5":
        raise ValueError(f"{name} must be an .h5 file name, got {str(out)!r}")
    return check_writable(out, name=name)


def run_simulation(
    parameters: RunParameters,
    out: str | Path,
    *,
    resume: bool = False,
    progress: Progress | None = None,
    backend: str = "auto",
    on_checkpoint: Checkpoint | None = None,
) -> Path:
    """Run to ``loading.strain_max`` and write ``out``; see the module docstring.

    ``on_checkpoint(state, rng, recorder)`` is called after each checkpoint is written (tests use it
    to interrupt a run).
    """
    out = check_run_output(out)  # before any work, not after the whole run
    saved = checkpoint_path(out)
    near_saved = near_fields_path(out)
    for target in (out, saved, near_saved):  # what a run killed mid-write left (kill -9)
        remove_stale_temporaries(target, stacklevel=3)
    model = build_model(parameters, backend=backend)
    near_key = parameters_hash(parameters)
    near = model.near_field
    if resume and saved.exists():
        try:
            stored = read_run(saved)
        except ValueError as error:  # a checkpoint cut short by a crash: start again
            moved = move_aside(saved)
            warnings.warn(
                f"{saved}: unreadable checkpoint moved to {moved.name} "
                f"({str(error).removeprefix(f'{saved}: ')}); "
                "the run starts from the beginning",
                stacklevel=2,
            )
            return run_simulation(
                parameters,
                out,
                resume=False,
                progress=progress,
                backend=backend,
                on_checkpoint=on_checkpoint,
            )
        if stored.parameters != parameters:
            raise ValueError(
                f"{saved} was made with other parameters; run without --resume or "
                "delete the checkpoint"
            )
        state, rng = stored.state, restore_generator(stored.rng_state)
        recorder = RunRecorder.from_arrays(stored.records, stored.snapshots)
        if near is not None and near_saved.exists():
            _restore_near_fields(model, near_saved, near_key)
    else:
        near_saved.unlink(missing_ok=True)  # a fresh run: near fields of an earlier one go
        rng = np.random.default_rng([parameters.seed, 1])
        state = prepare(model, rng)
        recorder = RunRecorder()

    def checkpoint(current_state, current_rng, current_recorder):
        write_run(saved, model, current_state, current_rng, current_recorder, status="checkpoint")
        if near is not None:
            near.save_computed(near_saved, near_key)
        if on_checkpoint is not None:
            on_checkpoint(current_state, current_rng, current_recorder)

    state = advance(model, state, rng, recorder, checkpoint=checkpoint, progress=progress)
    write_run(out, model, state, rng, recorder, status="complete")
    saved.unlink(missing_ok=True)
    near_saved.unlink(missing_ok=True)
    return out


#: Bumped whenever a change to the model code changes results; part of every cache key, so cached
#: runs made by an older model are never reused.
#: (Not bumped for a217134: a biaxial run's eps_v record, a diagnostic nothing feeds on, is summed
#: in element order instead of by a thread-count dependent BLAS ddot; <= 4e-15 relative, every
#: other record and state bit unchanged; CHANGELOG.md.)
MODEL_REVISION = 2  # 2: preparation falls back to global halving

#: Settings that change neither the physics nor a single bit of the results (the response-column
#: cache and its prefetching only change speed; checkpoints only when state is saved): left out of
#: cache keys.
_SPEED_ONLY = (
    ("dynamics", "cache_megabytes"),
    ("dynamics", "prefetch_columns"),
    ("dynamics", "probe_workers"),
    ("output", "checkpoint_seconds"),
)


#: Parameters added after the first cache keys were made, with the value that reproduces the
#: earlier model: left out of the key while they have it, so earlier cached runs stay valid.
_ADDED_WITH_DEFAULT = (
    (("mesh", "geometry"), "periodic"),
    (("mesh", "aspect"), None),
    (("loading", "platens"), None),
)


def _result_defining(parameters: RunParameters) -> dict:
    data = parameters.to_dict()
    for section, name in _SPEED_ONLY:
        data[section].pop(name)
    for (section, name), default in _ADDED_WITH_DEFAULT:
        if data[section][name] == default:
            data[section].pop(name)
    dynamics = data["dynamics"]
    if dynamics["response_backend"] == "exact":  # added later; its options mean nothing
        for name in ("response_backend", "near_radius", "far_field_interval"):
            dynamics.pop(name)
    if dynamics.get("response_backend") != "coarse_far_field":  # added later; mean nothing there
        for name in ("coarse_factor", "coarse_fit"):
            dynamics.pop(name)
    if dynamics["near_field_construction"] == "on_demand":  # added later; the earlier model
        for name in ("near_field_construction", "probe_separation"):
            dynamics.pop(name)
    if data["mesh"].get("geometry") == "biaxial":  # unset and explicit defaults: one key
        data["mesh"]["aspect"] = parameters.mesh.height / parameters.mesh.lx
        data["loading"]["platens"] = parameters.loading.platen_mode()
    return data


def parameters_hash(parameters: RunParameters) -> str:
    """Content hash (16 hex digits) of everything that defines a run's results: the parameters
    (less speed-only settings), the run-file format and :data:`MODEL_REVISION`."""
    text = json.dumps(
        {
            "format_version": FORMAT_VERSION,
            "model_revision": MODEL_REVISION,
            "parameters": _result_defining(parameters),
        },
        sort_keys=True,
        default=str,
    )
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def cached_run(
    parameters: RunParameters, cache_dir: str | Path, *, progress: Progress | None = None
) -> Path:
    """Path of the complete run file for ``parameters`` in ``cache_dir``, simulating only if absent.

    Files are named ``run-<parameters_hash>.h5``; an interrupted simulation resumes from its
    checkpoint. A file that cannot be read (truncated, foreign, half-synced) or whose stored
    parameters do not define the same results (a hash collision, a hand-edited file) is never
    reused: it is moved aside to ``*.corrupt-<timestamp>`` (a warning says so) and the run is
    recomputed.
    """
    out = Path(cache_dir) / f"run-{parameters_hash(parameters)}.h5"
    if out.exists():
        try:
            stored = read_run(out)
            usable = (
                _result_defining(stored.parameters) == _result_defining(parameters)
                and stored.complete
            )
            reason = "not a complete run of the requested parameters"
        except ValueError as error:  # truncated, foreign or half-synced
            usable, reason = False, str(error).removeprefix(f"{out}: ")  # the path once
        if usable:
            return out
        moved = move_aside(out)
        warnings.warn(f"{out}: {reason}; moved to {moved.name} and recomputed", stacklevel=2)
    return run_simulation(parameters, out, resume=True, progress=progress)

"""The search of ``ur-surface tune``: an optuna study whose trials run in worker processes.

- Sampler: optuna's TPE, seeded (``seed``). With one worker the trials run one after the
  other, so the same command gives the same trials (the simulation is seeded by ``sim.seed``).
  With several workers the order results come back in varies, and so do later suggestions.
- Workers: a process pool (spawn) of ``jobs`` processes; each trial is
  :func:`ur_surface_sim.tune.trial.run_trial`. Trials are asked and told through optuna's
  ask-and-tell interface in this process, so a worker that crashes (even one that dies) is a
  failed trial, and the pool is rebuilt.
- Storage: without one, in memory; with an optuna storage URL (``sqlite:///tune.db``, a
  PostgreSQL URL) every process running the same command with the same ``study`` name shares
  the trials: the sampler sees all of them, and each process stops asking once the study holds
  ``n_trials`` trials (any state), so N processes finish one budget together.
- Failures: a trial whose run faulted or crashed is told as ``FAIL``; its user attributes
  ``fault`` (the reason) and ``exit_code`` say why. Completed trials carry every figure as a
  user attribute (``angle``, ``position``, ``force``, ``weighted``).
"""

from __future__ import annotations

import multiprocessing as mp
import signal
import sys
import time
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass

from ur_surface_sim.tune.space import Param
from ur_surface_sim.tune.trial import TrialOutcome, TrialSpec, run_trial

__all__ = ["StudyMismatchError", "StudySetup", "open_study", "run_study"]


class StudyMismatchError(ValueError):
    """The named study in the storage was started with another search (estimator, params)."""


@dataclass(frozen=True)
class StudySetup:
    """What defines a study; processes joining one must agree on it."""

    name: str
    estimator: str
    scenario: str
    objective: str
    params: tuple[Param, ...]
    seed: int = 0

    def attrs(self) -> dict[str, object]:
        """The outcome as optuna user attributes."""
        return {"estimator": self.estimator, "scenario": self.scenario,
                "objective": self.objective,
                "params": [[p.key, p.low, p.high, p.log] for p in self.params]}


def _storage(url: str | None, attempts: int = 5):
    """The optuna storage for ``url``. Processes started together race to create the schema of
    a new database; the loser retries once the winner is done.
    """
    if url is None:
        return None
    import optuna

    # several processes write to one SQLite file: wait for its lock rather than fail
    kwargs = {"engine_kwargs": {"connect_args": {"timeout": 60}}} if url.startswith(
        "sqlite:") else {}
    for attempt in range(attempts):
        try:
            return optuna.storages.RDBStorage(url, **kwargs)
        except Exception:
            if attempt == attempts - 1:
                raise
            time.sleep(0.5 * (attempt + 1))
    raise AssertionError("unreachable")


def open_study(setup: StudySetup, storage: str | None):
    """Create the study, or join the one of that name in ``storage`` (checked to match)."""
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    sampler = optuna.samplers.TPESampler(seed=setup.seed, n_startup_trials=min(
        10, max(4, 3 * len(setup.params))))
    store = _storage(storage)
    for attempt in range(5):  # two processes creating one study at once: one of them retries
        try:
            study = optuna.create_study(storage=store, study_name=setup.name,
                                        direction="minimize", sampler=sampler,
                                        load_if_exists=True)
            break
        except Exception:
            if store is None or attempt == 4:
                raise
            time.sleep(0.5 * (attempt + 1))
    _agree(study, setup, storage)
    return study


#: [s] how long a process joining a study waits for the attributes its creator is still writing
ATTRS_WAIT = 5.0


def _agree(study, setup: StudySetup, storage: str | None, wait: float = ATTRS_WAIT) -> None:
    """Write the setup into a new study, or check the joined one's (StudyMismatchError).

    The creator writes the attributes one at a time: a process that joins meanwhile sees some of
    them, and waits up to ``wait`` [s] for the rest before it compares.
    """
    attrs = setup.attrs()
    known = study.user_attrs
    deadline = time.monotonic() + wait
    while known and not attrs.keys() <= known.keys() and time.monotonic() < deadline:
        time.sleep(0.05)
        known = study.user_attrs
    if not known:
        for k, v in attrs.items():
            study.set_user_attr(k, v)
        return
    diff = [k for k, v in attrs.items() if known.get(k) != v]
    if diff:
        raise StudyMismatchError(
            f"study {setup.name!r} in {storage} was started with other settings ("
            + ", ".join(f"{k}: {known.get(k)!r}, not {attrs[k]!r}" for k in diff)
            + "); give another --study name")


def _distributions(params: Sequence[Param]):
    import optuna

    return {p.key: optuna.distributions.FloatDistribution(p.low, p.high, log=p.log)
            for p in params}


def _init_worker(stop_event) -> None:
    global _STOP
    _STOP = stop_event
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent stops the runs
    signal.signal(signal.SIGTERM, signal.SIG_IGN)


_STOP = None


def _run_in_worker(spec: TrialSpec) -> TrialOutcome:
    return run_trial(spec, _STOP)


def _tell(study, trial, outcome: TrialOutcome, objective: str) -> None:
    import optuna

    trial.set_user_attr("worker", outcome.worker)
    trial.set_user_attr("exit_code", outcome.exit_code)
    if outcome.ok:
        for k, v in outcome.figures.items():
            trial.set_user_attr(k, v)
        study.tell(trial, outcome.value(objective))
    else:
        trial.set_user_attr("fault", outcome.reason)
        study.tell(trial, state=optuna.trial.TrialState.FAIL)


def _collect(study, objective: str, running: dict, done, on_done) -> bool:
    """Tell the finished trials; True when the pool broke (a worker died: the trials still in
    it are lost with it and told as failed).
    """
    broken = False
    for fut in done:
        trial = running.pop(fut)
        try:
            outcome = fut.result()
        except BrokenProcessPool:
            broken = True
            outcome = TrialOutcome(trial.number, False, "crashed: the worker process died",
                                   exit_code=-1)
        _tell(study, trial, outcome, objective)
        if on_done is not None:
            on_done(trial, outcome)
    if broken:
        for trial in running.values():
            _tell(study, trial, TrialOutcome(trial.number, False, "crashed: lost with a dead "
                                             "worker process", exit_code=-1), objective)
        running.clear()
    return broken


def run_study(
    study,
    setup: StudySetup,
    make_spec: Callable[[int, dict[str, float]], TrialSpec],
    n_trials: int,
    jobs: int,
    on_done: Callable[[object, TrialOutcome], None] | None = None,
) -> list[int]:
    """Ask, run and tell trials until the study holds ``n_trials``; returns the numbers of the
    trials this process ran. Raises KeyboardInterrupt after stopping the running trials (they
    are told as failed, reason "interrupted").
    """
    dists = _distributions(setup.params)
    ctx = mp.get_context("spawn")
    stop = ctx.Event()
    mine: list[int] = []
    running: dict = {}

    def new_pool() -> ProcessPoolExecutor:
        return ProcessPoolExecutor(jobs, mp_context=ctx, initializer=_init_worker,
                                   initargs=(stop,))

    def full() -> bool:
        return len(study.get_trials(deepcopy=False)) >= n_trials

    pool = new_pool()
    try:
        while True:
            while len(running) < jobs and not full():
                trial = study.ask(dists)
                spec = make_spec(trial.number, dict(trial.params))
                running[pool.submit(_run_in_worker, spec)] = trial
                mine.append(trial.number)
            if not running:
                return mine
            done, _ = wait(running, return_when=FIRST_COMPLETED)
            if _collect(study, setup.objective, running, done, on_done):
                pool.shutdown(wait=False, cancel_futures=True)
                pool = new_pool()
    except KeyboardInterrupt:
        _interrupt(study, running, stop)
        raise
    finally:
        pool.shutdown(wait=True, cancel_futures=True)
        sys.stderr.flush()


def _interrupt(study, running: dict, stop) -> None:
    """Stop the running trials and tell them as failed (reason "interrupted")."""
    import optuna

    stop.set()  # running simulations stop within 0.1 s of simulated time
    for fut, trial in running.items():
        fut.cancel()
        trial.set_user_attr("fault", "interrupted")
        study.tell(trial, state=optuna.trial.TrialState.FAIL)

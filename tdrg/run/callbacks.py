"""The Hydra callbacks (conf/config.yaml): what is refused, and what is set up, before any job.

Hydra turns a callback's exceptions into warnings and goes on, so a refusal here is one line
and exit 2 (`config.refuse`)."""

from __future__ import annotations

import logging
import os
import tempfile
import time
import uuid
from pathlib import Path
from typing import Any

from hydra.experimental.callback import Callback
from omegaconf import DictConfig, OmegaConf

from tdrg import handover
from tdrg.config import (
    MAX_RETRY_SECONDS,
    ConfigError,
    check_fresh_dir,
    check_known,
    refuse,
    to_config,
)
from tdrg.run.progress import start_sweep
from tdrg.tracking import sweeps
from tdrg.tracking.liveness import reap
from tdrg.tracking.names import TrackingError
from tdrg.tracking.runs import experiment_id, open_store

log = logging.getLogger(__name__)


class PreflightCallback(Callback):
    """What can be refused before any job starts (or is submitted to a cluster), refused there,
    in one line: a key the schema does not know, an output folder already in use, and (for a
    single run) a value out of range."""

    @staticmethod
    def _check(config: DictConfig, path: str, key: str) -> None:
        try:
            check_known(config)
            check_fresh_dir(path, key)
        except ConfigError as e:
            refuse(str(e))
        _check_writable(path, key)

    def on_run_start(self, config: DictConfig, **kwargs: Any) -> None:
        self._check(config, str(config.hydra.run.dir), "hydra.run.dir")
        _check_values(config)

    def on_multirun_start(self, config: DictConfig, **kwargs: Any) -> None:
        self._check(config, str(config.hydra.sweep.dir), "hydra.sweep.dir")
        params = OmegaConf.select(config, "hydra.sweeper.params") or {}
        sweeps_ = [f"{k}={v}" for k, v in OmegaConf.to_container(params).items()] if params else []
        _check_no_repeats([*sweeps_, *(OmegaConf.select(config, "hydra.overrides.task") or [])])


class StoreCallback(Callback):
    """Create the tracking store before any job starts, so parallel jobs never race for it;
    at a sweep's start, give it an id and record its size for the progress lines."""

    def _prepare(self, config: DictConfig, output_dir: str) -> None:
        uri = OmegaConf.select(config, "tracking.uri")
        seconds = OmegaConf.select(config, "tracking.retry_seconds") or 30.0
        handover.put(output_root=output_dir)  # what a signal's last line looks in (shutdown.py)
        if not 0 < float(seconds) <= MAX_RETRY_SECONDS:  # before retry_plan divides by it
            refuse(f"tracking.retry_seconds must be in (0, {MAX_RETRY_SECONDS}], got {seconds}")
        if uri:
            handover.put(store_uri=str(uri))
            try:
                client = open_store(str(uri), max(float(seconds), 1.0))
            except TrackingError as e:  # stop before any job starts (or is submitted)
                refuse(str(e))
            reap(client)  # runs of killed processes: KILLED, before any job looks for its own

    def on_run_start(self, config: DictConfig, **kwargs: Any) -> None:
        handover.put(id=f"single-{time.strftime('%Y%m%d-%H%M%S')}-{uuid.uuid4().hex[:6]}")
        self._prepare(config, str(config.hydra.run.dir))

    def on_multirun_start(self, config: DictConfig, **kwargs: Any) -> None:
        handover.put(id=f"sweep-{time.strftime('%Y%m%d-%H%M%S')}-{uuid.uuid4().hex[:6]}")
        params = OmegaConf.select(config, "hydra.sweeper.params") or {}
        params = OmegaConf.to_container(params, resolve=True) if params else {}
        overrides = list(OmegaConf.select(config, "hydra.overrides.task") or [])
        start_sweep(params, overrides)
        self._prepare(config, str(config.hydra.sweep.dir))
        _sweep_parent(config, overrides, params)

    def on_multirun_end(self, config: DictConfig, **kwargs: Any) -> None:
        sweeps.end_open()  # the parent run `_sweep_parent` started, as its children ended


def _sweep_parent(config: DictConfig, overrides: list[str], params: dict) -> None:
    """Start the sweep's parent run in its base experiment (none without a store to hold it);
    `sweeps.end_open` ends it."""
    uri = OmegaConf.select(config, "tracking.uri")
    if not uri:
        return
    try:
        client = open_store(str(uri))
        exp = experiment_id(
            client,
            str(OmegaConf.select(config, "tracking.experiment")),
            OmegaConf.select(config, "tracking.artifact_root"),
        )
        sweeps.start(client, exp, handover.get("id"), overrides, params)
    except Exception as e:  # the sweep goes on; its runs are not nested
        log.warning("no sweep parent run: %s", e)


def repeated(overrides: list[str]) -> tuple[str, str] | None:
    """The first sweep override that lists one value twice, (key, value): the sweep would run
    the same job twice, two owners of one run. None if there is none (or Hydra cannot parse
    them: it then says why itself)."""
    from hydra.core.override_parser.overrides_parser import OverridesParser

    try:
        parsed = OverridesParser.create().parse_overrides([str(o) for o in overrides])
        for o in parsed:
            if o.is_sweep_override():
                values = list(o.sweep_string_iterator())
                twice = [v for i, v in enumerate(values) if v in values[:i]]
                if twice:
                    return o.key_or_group, twice[0]
    except Exception:  # a syntax Hydra refuses with its own message
        return None
    return None


def _check_no_repeats(overrides: list[str]) -> None:
    twice = repeated(overrides)
    if twice is not None:
        key, value = twice
        refuse(f"{key}={value} is listed twice in the sweep: the same job would run twice")


def _check_values(config: DictConfig) -> None:
    """A single run's values, range-checked before the store opens (a bad value costs no
    store start-up); what only the job can resolve is left to the job."""
    job = OmegaConf.masked_copy(config, [k for k in config if k != "hydra"])
    try:
        to_config(job)
    except ConfigError as e:
        refuse(str(e))
    except Exception:  # e.g. an interpolation only the running job resolves
        pass


def _check_writable(path: str, key: str) -> None:
    """The output folder can be made and written in (Hydra would fail later with a traceback)."""
    p = Path(path)
    try:
        p.mkdir(parents=True, exist_ok=True)
        fd, probe = tempfile.mkstemp(prefix=".tdrg-probe-", dir=p)
        os.close(fd)
        os.unlink(probe)
    except OSError as e:
        refuse(f"{key}={path}: cannot write there ({e.strerror or type(e).__name__})")

"""The running service: settings, store, metrics and executors, started and stopped once."""

from __future__ import annotations

import logging
from dataclasses import dataclass

from .core.config import ServiceSettings
from .executor import JobRunner, SyncPool
from .metrics import ServiceMetrics
from .store import JobStore, Recovery

log = logging.getLogger("heliodon.service")


@dataclass
class Runtime:
    settings: ServiceSettings
    store: JobStore
    metrics: ServiceMetrics
    sync_pool: SyncPool
    runner: JobRunner
    recovered: list[Recovery]

    @classmethod
    def start(cls, settings: ServiceSettings) -> Runtime:
        """Open the store, settle jobs a stopped service left, start the workers."""
        settings.data_dir.mkdir(parents=True, exist_ok=True)
        settings.artifacts_dir.mkdir(parents=True, exist_ok=True)
        store = JobStore(settings.resolved_database_url)
        recovered = store.recover(max_attempts=settings.max_attempts)
        for r in recovered:
            log.warning("start-up: job %s %s", r.job_id, r.action)
        metrics = ServiceMetrics()
        sync_pool = SyncPool(settings.simulate, settings.sync_workers)
        runner = JobRunner(
            store,
            simulate_spec=settings.simulate,
            workers=settings.job_workers,
            artifacts_dir=settings.artifacts_dir,
            time_limit_s=settings.job_time_limit_s,
            metrics=metrics,
            limits={"max_patches": settings.max_patches, "max_rays": settings.max_rays},
        )
        runner.start()
        return cls(settings, store, metrics, sync_pool, runner, recovered)

    def stop(self) -> None:
        self.runner.close()
        self.sync_pool.close()
        self.store.close()

"""DaskSlot.split_blocks: how many row blocks a scene's form factors are built in."""

from __future__ import annotations

from types import SimpleNamespace

import pytest

from engine.scene import Scene
from service.examples import small_room

pytest.importorskip("distributed")


def blocks_for(workers: int, **settings) -> int:
    from service.executors.dask import DaskSlot

    ex = SimpleNamespace(
        settings=SimpleNamespace(**({"dask_split_patches": 1, "dask_form_factor_blocks": 0} | settings)),
        workers=lambda: workers,
    )
    return DaskSlot(ex).split_blocks(Scene.model_validate(small_room(settings={"quality": "draft"})))


def test_automatic_blocks_are_three_per_worker_and_none_on_one_worker():
    from service.executors.dask import BLOCKS_PER_WORKER

    assert blocks_for(2) == 2 * BLOCKS_PER_WORKER
    assert blocks_for(3) == 3 * BLOCKS_PER_WORKER
    assert blocks_for(1) == 0  # one geometry task: blocks would only queue on the one worker
    assert blocks_for(0) == 0


def test_stated_blocks_hold_on_any_cluster_and_small_scenes_are_not_split():
    assert blocks_for(1, dask_form_factor_blocks=3) == 3
    assert blocks_for(2, dask_form_factor_blocks=5) == 5
    assert blocks_for(2, dask_split_patches=10**9) == 0

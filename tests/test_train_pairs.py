"""Training samples: pure functions of (seed, sample number), partitioned over steps and processes."""
import numpy as np
import pytest

from structedit.datasets import SynthDataset
from structedit.delta import apply_delta
from structedit.pairs import (NeighborhoodPairs, ShapeCatalog, ShapeSamples, StepBatches, SyntheticBlockPairs,
                              epoch_order)
from structedit.shape import shapes_equal
from train_fixtures import synth_dir  # noqa: F401


def test_step_batches_split_each_step_over_processes():
    one = list(StepBatches(0, 3, batch_size=4))
    two = [list(StepBatches(0, 3, batch_size=2, rank=r, world=2)) for r in (0, 1)]
    assert len(one) == 3 and all(len(b) == 4 for b in one)
    for step in range(3):
        assert sorted(two[0][step] + two[1][step]) == one[step]
    assert list(StepBatches(2, 3, batch_size=4)) == one[2:]  # a resumed run restarts mid-stream
    assert len(StepBatches(5, 3, 4)) == 0


def test_accumulated_micro_batches_are_the_samples_of_one_large_batch():
    whole = [list(StepBatches(0, 3, batch_size=6, rank=r, world=2)) for r in (0, 1)]
    for rank in (0, 1):
        micro = list(StepBatches(0, 3, batch_size=2, rank=rank, world=2, accumulate=3))
        assert len(micro) == 9 == len(StepBatches(0, 3, 2, rank, 2, accumulate=3))
        for step in range(3):
            assert sum(micro[3 * step:3 * step + 3], []) == whole[rank][step]
    resumed = list(StepBatches(1, 3, batch_size=2, rank=1, world=2, accumulate=3))
    assert resumed == list(StepBatches(0, 3, batch_size=2, rank=1, world=2, accumulate=3))[3:]


def test_epoch_order_visits_every_item_once_and_changes_per_epoch():
    a, b = epoch_order(0, 0, 50), epoch_order(0, 1, 50)
    assert sorted(a) == list(range(50)) and sorted(b) == list(range(50))
    assert not np.array_equal(a, b)
    assert np.array_equal(a, epoch_order(0, 0, 50))


def test_synthetic_pairs_come_from_one_block_and_are_reproducible(synth_dir):
    data = SynthDataset(synth_dir, "train")
    pairs = SyntheticBlockPairs(data, data.kinds, seed=3)
    draws = [pairs.draw(n) for n in range(300)]
    assert draws == [SyntheticBlockPairs(data, data.kinds, seed=3).draw(n) for n in range(300)]
    assert draws != [SyntheticBlockPairs(data, data.kinds, seed=4).draw(n) for n in range(300)]
    assert {k for k, _, _ in draws} == {"chair", "sofa", "stool"}
    assert all(data.source(a) == data.source(b) for _, a, b in draws)
    assert all(data.source(a) < 3 for _, a, _ in draws)  # training sources only
    kind, a, b = draws[7]
    source, delta = pairs[7]
    assert shapes_equal(apply_delta(source, delta).root, data.load(kind, b).root, atol=1e-6)
    assert pairs.epoch_size() == len(data)


def test_neighborhood_pairs_draw_a_listed_neighbour(synth_dir):
    data = SynthDataset(synth_dir, "train", kinds=["stool"])
    shapes = data.shapes("stool")
    neighbors = np.stack([(np.arange(2) + i + 1) % len(shapes) for i in range(len(shapes))])
    pairs = NeighborhoodPairs(shapes, neighbors, seed=0)
    seen = set()
    for n in range(len(shapes)):  # one epoch visits every source once
        source, delta = pairs[n]
        i = next(k for k, s in enumerate(shapes) if s is source)
        seen.add(i)
        target = apply_delta(source, delta)
        assert any(shapes_equal(target.root, shapes[j].root, atol=1e-6) for j in neighbors[i])
    assert seen == set(range(len(shapes)))
    with pytest.raises(ValueError):
        NeighborhoodPairs(shapes, neighbors[:3], seed=0)


def test_shape_samples_cover_the_training_shapes_each_epoch(synth_dir):
    data = SynthDataset(synth_dir, "train", kinds=["sofa"])
    samples = ShapeSamples(ShapeCatalog(data, data.kinds), seed=1)
    n = samples.epoch_size()
    assert n == len(data.ids("sofa"))
    assert len({id(samples[i]) for i in range(n)}) == n

"""Model building blocks: the fast box distances equal chamfer.box_distance, pooling, matching."""
import itertools

import numpy as np
import torch

from models_fixtures import one_thread, random_box  # noqa: F401
from structedit.chamfer import box_distance
from structedit.nn import GroupNorm, box_loss, match_slots, scatter_max, slot_costs


def boxes(n, seed):
    rng = np.random.default_rng(seed)
    return torch.tensor(np.stack([random_box(rng) for _ in range(n)]), dtype=torch.float32)


def test_box_loss_has_the_values_and_gradients_of_box_distance():
    a, b = boxes(40, 0), boxes(40, 1)
    b[:5] = a[:5]  # equal boxes: distance 0
    b[5:10, :3] = a[5:10, :3]  # same centre, other size and rotation
    a1, a2 = a.clone().requires_grad_(), a.clone().requires_grad_()
    fast, slow = box_loss(a1, b), box_distance(a2, b)
    assert torch.allclose(fast, slow, atol=1e-6)
    assert torch.allclose(fast[:5], torch.zeros(5), atol=1e-6)
    fast.sum().backward()
    slow.sum().backward()
    assert torch.allclose(a1.grad, a2.grad, atol=1e-5)


def test_slot_costs_equal_box_distance_of_every_pair():
    gt, slots = boxes(7, 2), boxes(30, 3).view(3, 10, 10)
    parent = torch.tensor([0, 0, 1, 2, 2, 2, 2])
    expected = box_distance(gt.repeat_interleave(10, 0), slots[parent].reshape(-1, 10)).view(7, 10)
    assert torch.allclose(slot_costs(gt, slots, parent), expected, atol=1e-6)


def test_match_slots_is_the_optimal_assignment_per_parent():
    gt, slots = boxes(5, 4), boxes(8, 5).view(2, 4, 10)
    parent = torch.tensor([0, 0, 0, 1, 1])
    slot = match_slots(gt, slots, parent, [3, 2])
    cost = slot_costs(gt, slots, parent).numpy()
    for rows, p in (([0, 1, 2], 0), ([3, 4], 1)):
        best = min(sum(cost[r, c] for r, c in zip(rows, perm)) for perm in itertools.permutations(range(4), len(rows)))
        assert np.isclose(sum(cost[r, slot[r]] for r in rows), best)
        assert len(set(slot[rows].tolist())) == len(rows)


def test_scatter_max_and_group_norm():
    x = torch.tensor([[1.0, -2.0], [3.0, -5.0], [-1.0, -1.0]])
    out = scatter_max(x, torch.tensor([0, 0, 2]), 3)
    assert torch.equal(out, torch.tensor([[3.0, -2.0], [0.0, 0.0], [-1.0, -1.0]]))
    norm, reference = GroupNorm(4, 32), torch.nn.GroupNorm(4, 32)
    torch.nn.init.normal_(norm.weight)
    reference.load_state_dict(norm.state_dict())
    y = torch.randn(6, 32)
    assert torch.allclose(norm(y), reference(y), atol=1e-5)

"""The PointNet++ blocks, the network's outputs and the losses."""
import numpy as np
import pytest
import torch

from segmentation.losses import WEIGHTS, gt_masks, segmentation_losses, soft_iou
from segmentation.network import PartSegNet, SegmenterConfig
from segmentation.pointnet2 import SharedMLP, farthest_point_sample, gather, knn
from segmentation.train import learning_rate, tiny_config
from segmentation_fixtures import one_thread  # noqa: F401

pytestmark = pytest.mark.usefixtures("one_thread")


def test_fps_spreads_points_and_knn_is_exact():
    x = torch.rand(2, 200, 3)
    idx = farthest_point_sample(x, 16)
    assert idx.shape == (2, 16) and (idx[:, 0] == 0).all()
    assert all(len(set(row.tolist())) == 16 for row in idx)
    dist, nbr = knn(x[:, :5], x, 4)
    brute = torch.cdist(x[:, :5], x).pow(2).topk(4, largest=False)
    assert torch.equal(nbr, brute.indices) and torch.allclose(dist, brute.values, atol=1e-5)
    assert torch.equal(gather(x, nbr)[:, :, 0], x[:, :5])  # each point is its own nearest


def test_network_output_shapes():
    cfg = tiny_config(num_classes=10, num_masks=24)
    net = PartSegNet(cfg)
    out = net(torch.rand(3, 128, 3))
    assert out["sem_logits"].shape == (3, 128, 11)
    assert out["mask_logits"].shape == (3, 128, 25)
    assert out["conf"].shape == (3, 24) and ((out["conf"] > 0) & (out["conf"] < 1)).all()


@pytest.mark.parametrize("local_k", [0, 6])
def test_point_features_of_any_point_depend_on_its_position_alone(monkeypatch, local_k):
    import segmentation.network as network

    net = PartSegNet(tiny_config(num_classes=10, local_k=local_k)).eval()
    assert (net.local is None) == (local_k == 0)
    points = torch.rand(2, 128, 3)
    query = torch.cat([points[:, :40], torch.rand(2, 30, 3)], dim=1)  # (2, 70, 3)
    monkeypatch.setattr(network, "QUERY_CHUNK", 16)  # several chunks
    with torch.no_grad():
        xyz1, h1, _ = net.encode(points)
        feats = net.point_features(points, xyz1, h1, query)
        alone = net.point_features(points, xyz1, h1, query[:, 40:])
        sem = net(points)["sem_logits"]
    assert feats.shape == (2, 70, net.fp1.out_channels)
    torch.testing.assert_close(net.sem_head(feats[:, :40]), sem[:, :40])  # the input's own points
    torch.testing.assert_close(feats[:, 40:], alone)  # each query point independent of the others
    assert not torch.allclose(feats[:, 40:41], feats[:, 41:42])


def test_local_geometry_sees_the_nearest_points_alone():
    from segmentation.pointnet2 import LocalGeometry

    torch.manual_seed(0)
    local = LocalGeometry(4, 0.1, [8, 8]).eval()
    cloud = torch.rand(1, 60, 3)
    query = cloud[:, :5]
    near = torch.cdist(query, cloud).topk(4, largest=False).indices.unique()  # each query's 4 nearest
    far = cloud + 5.0  # every other point moved away
    far[0, near] = cloud[0, near]
    with torch.no_grad():
        torch.testing.assert_close(local(query, cloud), local(query, far))
        assert not torch.allclose(local(query, cloud), local(query + 0.05, cloud))  # offsets matter


def test_a_checkpoint_without_local_geometry_starts_a_network_with_it_unchanged(tmp_path):
    from segmentation.train import initial_weights
    from structedit.pretrained import checkpoint_dict, save_checkpoint

    torch.manual_seed(0)
    plain = PartSegNet(tiny_config(num_classes=10))
    plain.train()(torch.rand(2, 128, 3))  # batch-norm statistics away from the defaults
    save_checkpoint(tmp_path / "plain.pt", checkpoint_dict(plain.eval(), plain.config.to_dict()))
    grown = PartSegNet(tiny_config(num_classes=10, local_k=6))
    initial_weights(grown, str(tmp_path / "plain.pt"))
    points = torch.rand(2, 128, 3)
    with torch.no_grad():
        a, b = plain(points), grown.eval()(points)
    for key in a:
        torch.testing.assert_close(a[key], b[key])
    assert grown.local.mlp.layers[0].weight.abs().sum() > 0  # the branch itself is not zero: it can learn
    wide = PartSegNet(tiny_config(num_classes=10, fp_widths=([16], [12], [16])))
    save_checkpoint(tmp_path / "wide.pt", checkpoint_dict(wide, wide.config.to_dict()))
    with pytest.raises(ValueError, match="other widths"):
        initial_weights(PartSegNet(tiny_config(num_classes=10, local_k=6)), str(tmp_path / "wide.pt"))


def test_eval_mode_folds_batch_norm_into_linear_with_the_same_result():
    torch.manual_seed(0)
    mlp = SharedMLP([5, 8, 4])
    for layer in mlp.layers:
        if isinstance(layer, torch.nn.BatchNorm1d):  # statistics and affine parameters far from the defaults
            layer.running_mean.uniform_(-1, 1), layer.running_var.uniform_(0.5, 2)
            layer.weight.data.uniform_(0.5, 2), layer.bias.data.uniform_(-1, 1)
    x = torch.randn(3, 7, 5)
    mlp.eval()
    with torch.no_grad():
        folded = mlp(x)
        layered = mlp.layers(x.reshape(-1, 5)).reshape(3, 7, 4)  # Linear, BatchNorm, ReLU one by one
    torch.testing.assert_close(folded, layered)
    assert (layered > 0).any() and (layered == 0).any()


def test_config_round_trip():
    cfg = SegmenterConfig()
    assert SegmenterConfig.from_dict(cfg.to_dict()) == cfg
    import json
    assert SegmenterConfig.from_dict(json.loads(json.dumps(cfg.to_dict()))) == cfg


def test_soft_iou_and_masks():
    inst = torch.tensor([[0, 0, 1, -1]])
    masks, valid = gt_masks(inst, 3)
    assert masks.shape == (1, 3, 4) and valid.tolist() == [[True, True, False]]
    iou = soft_iou(masks[:, :2], masks)
    assert torch.allclose(iou[0, :2], torch.eye(2), atol=1e-5)


def test_perfect_prediction_has_minimal_mask_terms():
    inst = torch.tensor([[0, 0, 1, 1, -1, -1]])
    sem = torch.tensor([[1, 1, 2, 2, 0, 0]])
    logits = torch.full((1, 6, 4), -20.0)
    logits[0, [0, 1], 2] = 20  # GT instance 0 -> mask 2
    logits[0, [2, 3], 0] = 20  # GT instance 1 -> mask 0
    logits[0, [4, 5], 3] = 20  # other
    conf = torch.tensor([[1.0, 0.0, 1.0]])
    sem_logits = torch.nn.functional.one_hot(sem, 3).float() * 40
    terms = segmentation_losses({"sem_logits": sem_logits, "mask_logits": logits, "conf": conf}, sem, inst)
    assert set(terms) == set(WEIGHTS) | {"total"}
    assert terms["ins"].item() == pytest.approx(-1, abs=1e-4)
    assert terms["other"].item() == pytest.approx(-1, abs=1e-4)
    assert terms["sem"].item() < 1e-4 and terms["conf"].item() < 1e-6
    total = sum(WEIGHTS[k] * terms[k] for k in WEIGHTS)
    assert torch.isclose(terms["total"], total)


def test_loss_decreases_on_a_tiny_batch():
    from segmentation.clouds import make_cloud, normalize_points
    from segmentation_fixtures import chair, clean_config

    torch.manual_seed(0)
    clouds = [make_cloud(chair(arm=0, stretcher=0, back=0), np.random.default_rng(s), clean_config(n_points=128))
              for s in range(2)]
    pts = torch.tensor(np.stack([normalize_points(c.points)[0] for c in clouds]))
    sem = torch.tensor(np.stack([c.semantic for c in clouds]))
    ins = torch.tensor(np.stack([c.leaf for c in clouds]))
    net = PartSegNet(tiny_config(num_masks=8))
    opt = torch.optim.Adam(net.parameters(), lr=1e-2)
    first = None
    for _ in range(12):
        terms = segmentation_losses(net(pts), sem, ins)
        first = first if first is not None else terms["total"].item()
        opt.zero_grad()
        terms["total"].backward()
        opt.step()
    assert terms["total"].item() < first - 0.3
    with pytest.raises(ValueError, match="more than the 8 masks"):
        segmentation_losses(net(pts), sem, torch.full_like(ins, 9))


def test_learning_rate_schedule():
    assert learning_rate(0, 0.0, 1.0) == pytest.approx(0.01)  # warm-up
    assert learning_rate(99, 0.5, 1.0) == pytest.approx(1.0)
    assert learning_rate(500, 0.5, 1.0) == pytest.approx(0.505)
    assert learning_rate(999, 1.0, 1.0) == pytest.approx(0.01)

"""Self-describing checkpoints: save/load round trips, trainer checkpoints, bundled names, errors."""
from pathlib import Path

import pytest
import torch

from models_fixtures import one_thread, random_pairs, random_shape  # noqa: F401
from structedit import StructEdit, StructEditConfig, StructureNet, StructureNetConfig
from structedit.pretrained import checkpoint_dict, load_checkpoint, resolve_checkpoint, save_checkpoint


def test_structedit_round_trip_gives_identical_outputs(tmp_path):
    torch.manual_seed(0)
    model = StructEdit(StructEditConfig(feature_size=16, hidden_size=16, variational=False)).eval()
    path = tmp_path / "m.pt"
    model.save_pretrained(path)
    data = torch.load(path, weights_only=True)
    assert data["model_class"] == "StructEdit" and data["config"] == model.config.to_dict()
    loaded = StructEdit.from_pretrained(str(path))
    assert loaded.config == model.config and not loaded.training
    pairs = random_pairs(3)
    batch = model.collate(pairs)
    assert torch.equal(model.loss(batch)["total"], loaded.loss(batch)["total"])
    source = random_shape(7)
    a, b = model.generate(source, 3, seed=1), loaded.generate(source, 3, seed=1)
    assert all((x.root.box == y.root.box).all() and x.num_nodes() == y.num_nodes() for x, y in zip(a, b))


def test_half_precision_bundle_and_trainer_checkpoint(tmp_path):
    torch.manual_seed(0)
    model = StructureNet(StructureNetConfig(feature_size=16, hidden_size=16)).eval()
    model.save_pretrained(tmp_path / "half.pt", half=True)
    half = torch.load(tmp_path / "half.pt", weights_only=True)
    assert all(v.dtype == torch.float16 for v in half["model"].values() if v.is_floating_point())
    loaded = StructureNet.from_pretrained(tmp_path / "half.pt")
    shapes = [random_shape(1), random_shape(2)]
    assert torch.allclose(model.encode(shapes), loaded.encode(shapes), atol=2e-2)
    optimizer_state = {"state": {0: {"step": torch.tensor(3.0), "exp_avg": torch.zeros(3)}},
                       "param_groups": [{"lr": 1e-3, "params": [0]}]}
    trainer = {"config": model.config.to_dict(), "model": model.state_dict(),
               "optimizer": optimizer_state, "step": 12}  # what train.py may write
    torch.save(trainer, tmp_path / "ckpt.pt")
    assert torch.equal(StructureNet.from_pretrained(tmp_path / "ckpt.pt").encode(shapes), model.encode(shapes))
    save_checkpoint(tmp_path / "sub" / "c.pt", checkpoint_dict(model, model.config.to_dict(), step=3))
    assert load_checkpoint(tmp_path / "sub" / "c.pt")["step"] == 3


def test_errors(tmp_path):
    model = StructureNet(StructureNetConfig(feature_size=16, hidden_size=16))
    model.save_pretrained(tmp_path / "snet.pt")
    with pytest.raises(ValueError, match="StructureNet checkpoint"):
        StructEdit.from_pretrained(tmp_path / "snet.pt")
    with pytest.raises(OSError):
        StructEdit.from_pretrained(tmp_path / "missing.pt")
    with pytest.raises(OSError, match="bundled"):
        resolve_checkpoint("no_such_weights")
    (tmp_path / "junk.pt").write_bytes(b"not a checkpoint")
    with pytest.raises(ValueError):
        StructureNet.from_pretrained(tmp_path / "junk.pt")
    torch.save({"config": {}, "model": {}, "code": Path}, tmp_path / "code.pt")  # a pickled class: refused, one line
    with pytest.raises(ValueError, match="objects other than tensors") as refused:
        StructureNet.from_pretrained(tmp_path / "code.pt")
    assert "\n" not in str(refused.value)
    torch.save({"model": {}}, tmp_path / "noconfig.pt")
    with pytest.raises(ValueError, match="config"):
        StructureNet.from_pretrained(tmp_path / "noconfig.pt")
    with pytest.raises(ValueError, match="unknown settings"):
        StructureNetConfig.from_dict({"feature_size": 8, "colour": "red"})

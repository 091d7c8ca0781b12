"""A validation split of a StructureNet folder's train split, for choosing a hyperparameter without the test split.

Writes ``--out/<cat>_hier/`` with ``train.txt`` (the train ids not held out, in their order) and
``test.txt`` (the held-out ``--share`` of them, a seeded draw), symbolic links to the shapes' JSON files
and the folder's ``taxonomy.txt`` if it has one: ``structedit train`` then trains on the rest and
``structedit evaluate`` judges on the held-out shapes, both by the folder's ordinary split names.

``--neighbors`` (optional): a geo neighbourhood cache of a run on the full train split
(``neighbors_geo_k<K>_p<P>_<cat>.npy``, rows in ``train.txt`` order, nearest first). Its rows for the
kept shapes, with the held-out neighbours dropped, are the exact k-NN inside the kept shapes for every
k up to the fewest left in a row; that k and its cache go to ``--run-dir``, so that a run there skips
the neighbourhood computation (pass the printed ``--k`` to ``structedit train``).

``python benchmarks/validation_split.py --data /work/data/real/chair_hier --out /work/data/val_chair --neighbors /work/runs/real/se_ae_chair/neighbors_geo_k100_p256_chair.npy --run-dir /work/runs/val/se_vae_chair_db10``
"""
from __future__ import annotations

import argparse
import os
import re
from pathlib import Path

import numpy as np


def held_out(ids: list[str], share: float, seed: int) -> set[str]:
    """A seeded ``share`` of ``ids``, at least one."""
    count = max(1, round(share * len(ids)))
    return set(np.random.default_rng(seed).choice(ids, size=count, replace=False).tolist())


def kept_neighbors(full: np.ndarray, keep: np.ndarray) -> np.ndarray:
    """(S, K) neighbours over all shapes -> (S', k) over the kept ones, re-indexed, nearest first;
    k is the fewest kept neighbours of any kept row. ``keep``: (S,) bool."""
    new_index = np.cumsum(keep) - 1
    rows = [new_index[row[keep[row]]] for row in full[keep]]
    k = min(len(r) for r in rows)
    return np.stack([r[:k] for r in rows]).astype(np.int64)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--data", required=True, help="a <cat>_hier folder with train.txt")
    p.add_argument("--out", required=True, help="the validation folder to write (holds <cat>_hier/)")
    p.add_argument("--share", type=float, default=0.15, help="share of the train ids held out")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--neighbors", help="a geo neighbourhood cache of the full train split")
    p.add_argument("--run-dir", help="where the kept shapes' cache goes (with --neighbors)")
    args = p.parse_args()
    src = Path(args.data).resolve()
    ids = [line.split()[0].removesuffix(".json") for line in (src / "train.txt").read_text().splitlines() if line.strip()]
    val = held_out(ids, args.share, args.seed)
    dst = Path(args.out) / src.name
    dst.mkdir(parents=True, exist_ok=True)
    (dst / "train.txt").write_text("".join(f"{i}\n" for i in ids if i not in val))
    (dst / "test.txt").write_text("".join(f"{i}\n" for i in ids if i in val))
    if (src / "taxonomy.txt").exists():
        (dst / "taxonomy.txt").write_text((src / "taxonomy.txt").read_text())
    for i in ids:
        link = dst / f"{i}.json"
        if not link.exists():
            os.symlink(src / f"{i}.json", link)
    print(f"{dst}: {len(ids) - len(val)} train, {len(val)} held out")
    if args.neighbors:
        full = np.load(args.neighbors)
        if len(full) != len(ids):
            raise SystemExit(f"{args.neighbors}: {len(full)} rows for {len(ids)} train shapes")
        nb = kept_neighbors(full, np.array([i not in val for i in ids]))
        name = re.sub(r"_k\d+_", f"_k{nb.shape[1]}_", Path(args.neighbors).name)
        run_dir = Path(args.run_dir)
        run_dir.mkdir(parents=True, exist_ok=True)
        np.save(run_dir / name, nb)
        print(f"{run_dir / name}: k = {nb.shape[1]} (pass --k {nb.shape[1]})")


if __name__ == "__main__":
    main()

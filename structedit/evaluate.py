"""``structedit evaluate``: the paper's edit reconstruction, generation and transfer errors (Tables 1-3).

On the test split of a folder written by ``structedit synth``, for StructEdit, StructureNet and the
Identity baseline, every distance divided by the neighbourhood radius r_N:

- ``--task recon`` (Table 1, E_r): for each source and each of its neighbours, StructEdit encodes the
  true delta, decodes it (with the mean code) against the source and applies it; StructureNet
  reconstructs the neighbour itself (encode to the mean, decode); Identity returns the source.
  The error is the distance from the neighbour to the result.
- ``--task generate`` (Table 2, E_q / E_c / E_qc): ``--samples`` (100) shapes per source: StructEdit
  ``generate`` (z ~ N(0, I)); StructureNet decodes enc(source) + sigma N(0, I) for each ``--sigmas``
  (0.2, 0.5, 1.0); Identity is the source alone. With M[k, j] the distance between neighbour k and
  sample j: quality E_q = mean_j min_k M, coverage E_c = mean_k min_j M, E_qc = E_q + E_c; each
  averaged over the sources. The structural distance divides the unmatched nodes by the sample's
  nodes for quality and by the neighbour's for coverage (as the original).
- ``--task transfer`` (Table 3, E_t): for the dataset's (A, B, C, D) tuples of the columns chair,
  sofa, stool, chair->sofa, chair->stool: StructEdit encodes delta(A -> B) with A, decodes it against
  C and applies it; StructureNet decodes z_B - z_A + z_C; Identity returns C. The error is the
  distance from D.
- ``--task segment`` / ``--task image`` run ``segmentation.evaluate`` / ``imaging.evaluate`` with
  the other arguments.

Choices (the paper is silent; the original's radii are precomputed constants):

- Sources are the distinct shapes of each kind's test split (sofas and stools repeat variants), in
  a seeded random order that visits the synthetic sources (blocks) round-robin: the first B
  sources of a kind with B test blocks are one variant of every test source shape, so ``--limit
  B`` (50 for ``structedit synth`` defaults) evaluates all test sources once; ``--limit N`` takes
  the first N sources (or tuples) of each column.
- The neighbourhood of a source is its synthetic block (the 96 variants of its source, the
  training neighbourhood): ``--neighbors`` (20) distinct variants other than the source itself,
  drawn with a seed; a block with fewer has them all (stools: 7, sofas: 23).
- r_N is computed on the test split: the mean distance from the first ``--radius-sources`` (100)
  sources of each kind to their neighbours, pooled over the kinds (one radius per dataset, as the
  paper's), geometric d_geo(neighbour, source) and structural ``struct_distance(neighbour,
  source)`` (unmatched nodes over the neighbour's); generation quality uses the structural radius
  with the source's node count instead. So the Identity recon error is 1 by construction when the
  sources evaluated are the radius sources.
- Distances: ``geo_distance`` (2048 independent points per shape, one k-d tree per shape reused
  for all its comparisons) and ``struct_distance``; model calls are batched (``--batch-size``),
  distances can be spread over ``--workers`` processes.
- Spread: every number comes with a bootstrap 95% interval (``--bootstrap`` resamples, default
  1000, seeded): the units resampled are the sources (recon: a source with its neighbours;
  generate: a source with its samples) or the tuples (transfer), the same resamples for every
  method; r_N is held fixed. The "avg" column resamples each column independently.

The JSON is ``{method: {column: {"geo": float, "st": float, "geo_ci": [lo, hi], "st_ci": [lo, hi],
"n": units}}}`` (E_qc for ``generate``); the tables are printed as markdown with the intervals.

On a StructureNet folder (``<cat>_hier/`` with a test list, e.g. from ``structedit
import-shapeassembly``) the paper's PartNet protocol replaces the synthetic blocks (``recon`` and
``generate``; transfer needs the synthetic tuples):

- each category is evaluated on its own, with its own r_N and by default its bundled real-structure
  models (``real_<cat>_structedit_vae``, ``real_<cat>_structurenet_ae|vae``; a category without
  them is skipped with a note); the columns are the categories;
- every test shape is a source, in a seeded order; its neighbourhood is its ``--neighbors`` (20)
  nearest other test shapes by the geometric distance (N^g; ``--neighborhood struct``: by the
  structural distance, N^s). The geo ranking uses
  ``--neighbor-points`` (256) surface points per shape, batched (the paper's 2048 would take hours
  here); every reported distance uses 2048;
- shapes whose taxonomy differs from the models' are converted where a conversion exists: PartNet
  chairs (``partnet_chair``) for models of the synthetic vocabulary go through
  ``structedit.vocabulary.coarsen_chair``.
"""
from __future__ import annotations

import argparse
import importlib
import json
import sys
import zlib
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from .errors import InputError

TASKS = ("recon", "generate", "transfer", "segment", "image")
DELEGATED = {"segment": "segmentation.evaluate", "image": "imaging.evaluate"}
TRANSFER_COLUMNS = ("chair", "sofa", "stool", "chair->sofa", "chair->stool")
DEFAULT_MODELS = {
    "recon": ("structedit_vae", "structurenet_ae"),
    "generate": ("structedit_vae", "structurenet_vae"),
    "transfer": ("structedit_vae", "structurenet_vae"),
}
IDENTITY = "Identity"


def build_parser() -> argparse.ArgumentParser:
    from .cli_util import add_device_option, make_parser, positive_float, seed_value

    p = make_parser("structedit evaluate", __doc__.split("\n\n")[0])
    p.add_argument("--task", required=True, choices=TASKS, help="what to evaluate; segment and image take their own options (not --model: --segmenter, --image-encoder), listed by `structedit evaluate --task segment --help` / `--task image --help`")
    p.add_argument("--json", required=True, metavar="OUT", help="write {method: {column: {geo, st, geo_ci, st_ci, n}}} here")
    p.add_argument("--data", required=True, help="a folder written by `structedit synth`, or a StructureNet "
                   "folder of real structures (<cat>_hier/ with test.txt); its test split")
    p.add_argument("--model", nargs="+", metavar="NAME_OR_PATH",
                   help="StructEdit / StructureNet checkpoints or bundled names (default: the bundled "
                        "structedit_vae and structurenet_ae (recon) or structurenet_vae; on a StructureNet "
                        "folder, the real_<category>_* models of its categories)")
    p.add_argument("--limit", type=int, help="evaluate the first N sources / tuples of each column (default: all)")
    p.add_argument("--kinds", nargs="+", help="kinds to evaluate (default: all of the data)")
    p.add_argument("--neighbors", type=int, default=20, help="neighbours per source (default 20)")
    p.add_argument("--neighborhood", choices=("geo", "struct"), default="geo",
                   help="StructureNet folders: neighbours by geometry (N^g) or by structure (N^s) (default geo)")
    p.add_argument("--neighbor-points", type=int, default=256,
                   help="StructureNet folders: surface points per shape ranking the k-NN neighbours (default 256)")
    p.add_argument("--samples", type=int, default=100, help="generated samples per source (default 100)")
    p.add_argument("--sigmas", type=positive_float, nargs="+", default=[0.2, 0.5, 1.0],
                   help="StructureNet generation: latent noise levels (default 0.2 0.5 1.0)")
    p.add_argument("--radius-sources", type=int, default=100, help="sources per kind for r_N (default 100)")
    p.add_argument("--batch-size", type=int, default=64, help="shapes per model call (default 64)")
    p.add_argument("--seed", type=seed_value, default=0, help="source order, neighbours and samples (default 0)")
    p.add_argument("--threads", type=int, help="torch threads (default: torch's)")
    p.add_argument("--workers", type=int, default=1, help="processes computing distances (default 1)")
    p.add_argument("--bootstrap", type=int, default=1000, help="bootstrap resamples for the 95%% intervals (default 1000)")
    p.add_argument("--quiet", action="store_true", help="no progress bars")
    p.add_argument("--debias", action="store_true",
                   help="StructEdit's decoded sizes less those its code of 'no edit' decodes to, as edit_pointcloud")
    add_device_option(p)
    return p


# ---------------------------------------------------------------- test sources and neighbourhoods


@dataclass
class EvalSet:
    """The test split's sources per kind (seeded order) and their blocks (distinct ids per source)."""

    data: object
    kinds: tuple[str, ...]
    sources: dict[str, list[str]]
    blocks: dict[str, dict[int, list[str]]]
    k: int
    seed: int
    knn: dict[str, dict[str, list[str]]] | None = None  # StructureNet folders: kind -> source -> neighbours

    @classmethod
    def from_data(cls, data, kinds: Sequence[str], k: int, seed: int) -> "EvalSet":
        sources, blocks = {}, {}
        for n, kind in enumerate(kinds):
            distinct = [i for i in data.ids(kind) if data.first_identical(kind, i) == i]
            shuffled = [distinct[i] for i in np.random.default_rng([seed, n]).permutation(len(distinct))]
            taken: dict[int, int] = {}  # block -> its variants already placed: round-robin over the blocks
            rounds = []
            for i in shuffled:
                rounds.append(taken.get(data.source(i), 0))
                taken[data.source(i)] = rounds[-1] + 1
            sources[kind] = [shuffled[j] for j in sorted(range(len(shuffled)), key=lambda j: (rounds[j], j))]
            blocks[kind] = {}
            for i in distinct:
                blocks[kind].setdefault(data.source(i), []).append(i)
        return cls(data, tuple(kinds), sources, blocks, k, seed)

    @classmethod
    def from_knn(cls, data, kind: str, k: int, seed: int, n_points: int, progress: bool,
                 metric: str = "geo", workers: int = 1) -> "EvalSet":
        """Every test shape of one category a source (seeded order), its k nearest test shapes by
        ``metric`` (geo: N^g, struct: N^s) its neighbourhood."""
        from .neighborhoods import fastest_backend, knn_neighborhoods

        ids = data.ids(kind)
        if len(ids) < 2:
            raise InputError(f"{kind}: the test split needs at least 2 shapes, has {len(ids)}")
        k = min(k, len(ids) - 1)
        nb = knn_neighborhoods(data.shapes(kind), k, metric, n_points=n_points, backend=fastest_backend(n_points),
                               progress=progress, workers=workers)
        knn = {kind: {ids[i]: [ids[j] for j in row] for i, row in enumerate(nb.indices)}}
        order = np.random.default_rng([seed, 0]).permutation(len(ids))
        return cls(data, (kind,), {kind: [ids[i] for i in order]}, {}, k, seed, knn)

    def neighbors(self, kind: str, source_id: str) -> list[str]:
        """Up to k distinct variants of the source's block in the split, the source excluded (or the
        k-NN neighbours of a StructureNet folder's source)."""
        if self.knn is not None:
            return self.knn[kind][source_id]
        block = self.blocks[kind][self.data.source(source_id)]
        candidates = [i for i in block if i != source_id]
        if len(candidates) > self.k:
            pick = np.random.default_rng([self.seed, int(source_id)]).choice(len(candidates), self.k, replace=False)
            candidates = [candidates[i] for i in sorted(pick)]
        return candidates

    def load(self, kind: str, ids: Sequence[str]) -> list:
        return [self.data.load(kind, i) for i in ids]


@dataclass
class Radius:
    """r_N: geo, st (over the neighbour's nodes) and st_q (over the source's nodes)."""

    geo: float
    st: float
    st_q: float

    def text(self) -> str:
        return f"r_N: geo {self.geo:.5f}, st {self.st:.5f} (quality st {self.st_q:.5f})"


def distances(refs: Sequence, outs: Sequence) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per pair: geo_distance(ref, out), unmatched/|ref| and unmatched/|out|; each (P,)."""
    from .distances import geo_distance

    geo = np.array([geo_distance(r, o) for r, o in zip(refs, outs)], dtype=np.float64)
    return (geo, *struct_distances(refs, outs))


def struct_distances(refs: Sequence, outs: Sequence) -> tuple[np.ndarray, np.ndarray]:
    """Per pair: unmatched nodes over |ref| (``struct_distance``) and over |out|; each (P,)."""
    from .distances import struct_distance

    st = np.array([struct_distance(r, o) for r, o in zip(refs, outs)], dtype=np.float64)
    unmatched = st * np.array([r.num_nodes() for r in refs])
    return st, unmatched / np.array([o.num_nodes() for o in outs])


class DistancePool:
    """``distances`` of many pairs, spread over ``workers`` processes (inline for 1)."""

    def __init__(self, workers: int = 1):
        self.executor = None
        if workers > 1:
            import multiprocessing
            from concurrent.futures import ProcessPoolExecutor

            self.executor = ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("spawn"),
                                                initializer=_single_thread)

    def submit(self, fn: Callable, *args):
        """A future-like object whose ``result()`` is ``fn(*args)``."""
        if self.executor is not None:
            return self.executor.submit(fn, *args)
        return _Done(fn(*args))

    def distances(self, refs: Sequence, outs: Sequence, chunk: int = 64):
        """``distances(refs, outs)``, computed in chunks of pairs."""
        parts = [self.submit(distances, refs[sl], outs[sl]) for sl in chunks(len(refs), chunk)]
        results = [p.result() for p in parts]
        return tuple(np.concatenate([r[i] for r in results]) for i in range(3))

    def close(self) -> None:
        if self.executor is not None:
            self.executor.shutdown()


class _Done:
    def __init__(self, value):
        self.value = value

    def result(self):
        return self.value


def _single_thread() -> None:
    import torch

    torch.set_num_threads(1)


def neighborhood_radius(test: EvalSet, per_kind: int, progress: bool, pool: DistancePool | None = None) -> Radius:
    """The mean distance of the first ``per_kind`` sources of each kind to their neighbours."""
    from tqdm import tqdm

    pool = pool or DistancePool()
    refs, outs = [], []
    for kind in test.kinds:
        for s in test.sources[kind][:per_kind]:
            nbs = test.load(kind, test.neighbors(kind, s))
            refs += nbs
            outs += [test.data.load(kind, s)] * len(nbs)
    if not refs:
        raise InputError("no test sources to compute r_N from")
    with tqdm(total=1, desc=f"r_N ({len(refs)} pairs)", disable=not progress) as bar:
        # quality normalises by the generated (here: source) nodes: unmatched / |source|
        geo, st, st_q = pool.distances(refs, outs)
        bar.update(1)
    r = Radius(float(geo.mean()), float(st.mean()), float(st_q.mean()))
    if min(r.geo, r.st, r.st_q) <= 0:
        raise InputError(f"degenerate neighbourhoods ({r.text()}): the test sources equal their neighbours")
    return r


# ---------------------------------------------------------------------------------- the models


@dataclass
class Methods:
    """The models evaluated, by display name (StructEdit first or StructureNet first)."""

    structedit: dict[str, object]
    structurenet: dict[str, object]


def load_models(names: Sequence[str], device="cpu", debias: bool = False) -> Methods:
    """Load checkpoints / bundled names onto ``device``; each goes to StructEdit or StructureNet by its class
    (StructEdit's ``debias`` set as given)."""
    from .pretrained import load_checkpoint

    modules = {"StructEdit": "structedit.model_structedit", "StructureNet": "structedit.model_structurenet"}
    found: dict[str, list[tuple[str, object]]] = {"StructEdit": [], "StructureNet": []}
    for name in names:
        kind = load_checkpoint(name).get("model_class")
        if kind not in modules:
            raise InputError(f"{name}: not a StructEdit or StructureNet checkpoint")
        model_cls = getattr(importlib.import_module(modules[kind]), kind)
        model = model_cls.from_pretrained(name).to(device)
        if kind == "StructEdit":
            model.debias = debias
        found[kind].append((Path(str(name)).stem, model))

    def named(label: str, models: list) -> dict[str, object]:
        if len(models) == 1:
            return {label: models[0][1]}
        return {f"{label} ({stem})": m for stem, m in models}

    return Methods(named("StructEdit", found["StructEdit"]), named("StructureNet", found["StructureNet"]))


def default_models(task: str) -> list[str]:
    """The task's bundled defaults (a missing one is an ``InputError``)."""
    from .pretrained import resolve_checkpoint

    for name in DEFAULT_MODELS[task]:
        try:
            resolve_checkpoint(name)
        except OSError:
            raise InputError(f"no bundled weights {name}; pass --model") from None
    return list(DEFAULT_MODELS[task])


def chunks(n: int, size: int):
    for start in range(0, n, size):
        yield slice(start, min(n, start + size))


def structedit_apply(model, sources: list, delta_sources: list, targets: list, batch_size: int) -> list:
    """For each i: encode delta(delta_sources[i] -> targets[i]) with delta_sources[i] (mean code),
    decode against sources[i] and apply it to sources[i]."""
    from .delta import apply_delta, compute_delta

    out = []
    for sl in chunks(len(sources), batch_size):
        deltas = [compute_delta(a, b) for a, b in zip(delta_sources[sl], targets[sl])]
        z = model.encode_delta(delta_sources[sl], deltas)
        decoded = model.decode_delta(sources[sl], z)
        out.extend(apply_delta(s, d) for s, d in zip(sources[sl], decoded))
    return out


def structurenet_decode(model, z, batch_size: int) -> list:
    out = []
    for sl in chunks(len(z), batch_size):
        out.extend(model.decode(z[sl]))
    return out


def structurenet_encode(model, shapes: list, batch_size: int):
    import torch

    return torch.cat([model.encode(shapes[sl]) for sl in chunks(len(shapes), batch_size)])


# ------------------------------------------------------------------------------------ the tasks


Results = dict  # {method: {column: {"geo": float, "st": float, "geo_ci": [lo, hi], "st_ci": [lo, hi], "n": int}}}
Units = dict  # {method: {column: {key: (n,) float64, one value per unit (source or tuple)}}}


def summarize(units: Units, resamples: int, seed: int) -> Results:
    """Means and bootstrap 95% intervals of per-unit values, plus an "avg" column.

    Every method gets the same resamples of a column's units (paired); "avg" is the mean of the
    column means and its interval comes from the mean of each resample's column means.
    """
    results: Results = {}
    draws: dict[str, np.ndarray] = {}
    for method, columns in units.items():
        results[method] = {}
        replicates: dict[str, list[np.ndarray]] = {}
        for column, keys in columns.items():
            n = len(next(iter(keys.values())))
            if column not in draws:
                rng = np.random.default_rng([seed, zlib.crc32(column.encode())])
                draws[column] = rng.integers(0, n, (resamples, n))
            cell: dict = {}
            for key, values in keys.items():
                means = np.asarray(values, dtype=np.float64)[draws[column]].mean(1)  # (resamples,)
                replicates.setdefault(key, []).append(means)
                cell[key] = float(np.mean(values))
                cell[f"{key}_ci"] = _interval(means)
            cell["n"] = n
            results[method][column] = cell
        avg: dict = {}
        for key, means in replicates.items():
            avg[key] = float(np.mean([results[method][c][key] for c in columns]))
            avg[f"{key}_ci"] = _interval(np.mean(means, axis=0))
        avg["n"] = sum(results[method][c]["n"] for c in columns)
        results[method]["avg"] = avg
    return results


def _interval(means: np.ndarray) -> list[float]:
    lo, hi = np.percentile(means, [2.5, 97.5])
    return [float(lo), float(hi)]


def per_source_means(values: np.ndarray, owner: np.ndarray, n_sources: int) -> np.ndarray:
    """(P,) values of pairs and (P,) their source index -> (n_sources,) mean per source."""
    return np.bincount(owner, values, n_sources) / np.bincount(owner, minlength=n_sources)


def evaluate_recon(test: EvalSet, methods: Methods, radius: Radius, limit: int | None, batch_size: int,
                   progress: bool, pool: DistancePool) -> Units:
    from tqdm import tqdm

    units: Units = {}
    for kind in test.kinds:
        chosen = test.sources[kind][:limit]
        pairs = [(k, s, n) for k, s in enumerate(chosen) for n in test.neighbors(kind, s)]
        owner = np.array([k for k, _, _ in pairs])
        sources = [test.data.load(kind, s) for _, s, _ in pairs]
        targets = [test.data.load(kind, n) for _, _, n in pairs]
        outputs = {IDENTITY: sources}
        for name, model in methods.structurenet.items():
            z = structurenet_encode(model, targets, batch_size)
            outputs[name] = structurenet_decode(model, z, batch_size)
        for name, model in methods.structedit.items():
            outputs[name] = structedit_apply(model, sources, sources, targets, batch_size)
        for name, shapes in tqdm(outputs.items(), desc=f"recon {kind}", disable=not progress):
            geo, st, _ = pool.distances(targets, shapes)
            units.setdefault(name, {})[kind] = {"geo": per_source_means(geo / radius.geo, owner, len(chosen)),
                                                "st": per_source_means(st / radius.st, owner, len(chosen))}
    return units


def quality_coverage(neighbors: list, samples: list) -> dict[str, float]:
    """Raw E_q and E_c (geo and st) of one source's samples against its neighbours."""
    from .distances import geo_distance_matrix

    refs = [n for n in neighbors for _ in samples]
    outs = [s for _ in neighbors for s in samples]
    geo = geo_distance_matrix(neighbors, samples)  # (N, S)
    st_c, st_q = (m.reshape(len(neighbors), len(samples)) for m in struct_distances(refs, outs))
    return {"geo_q": geo.min(0).mean(), "geo_c": geo.min(1).mean(),
            "st_q": st_q.min(0).mean(), "st_c": st_c.min(1).mean()}


def evaluate_generate(test: EvalSet, methods: Methods, radius: Radius, limit: int | None, samples: int,
                      sigmas: Sequence[float], batch_size: int, seed: int, progress: bool,
                      pool: DistancePool | None = None) -> tuple[Units, Units]:
    """(E_qc per source, the separate E_q / E_c per source: {method: {column: {geo_q, geo_c, st_q, st_c}}})."""
    import torch
    from tqdm import tqdm

    pool = pool or DistancePool()
    futures: dict[str, dict[str, list]] = {}  # every kind's distances are submitted before any is awaited
    for kind in test.kinds:
        per_method = futures[kind] = {}
        for s in tqdm(test.sources[kind][:limit], desc=f"generate {kind}", disable=not progress):
            source = test.data.load(kind, s)
            nbs = test.load(kind, test.neighbors(kind, s))
            generated = {IDENTITY: [source]}
            for name, model in methods.structurenet.items():
                mu = model.encode([source])  # (1, D)
                g = torch.Generator().manual_seed(seed * 1_000_003 + int(s))
                noise = torch.randn((samples, mu.shape[1]), generator=g)
                for sigma in sigmas:
                    generated[f"{name}_{sigma:g}"] = structurenet_decode(model, mu + sigma * noise, batch_size)
            for name, model in methods.structedit.items():
                generated[name] = model.generate(source, samples, seed=seed * 1_000_003 + int(s))
            for name, shapes in generated.items():
                per_method.setdefault(name, []).append(pool.submit(quality_coverage, nbs, shapes))
    scale = {"geo_q": radius.geo, "geo_c": radius.geo, "st_q": radius.st_q, "st_c": radius.st}
    details: Units = {}
    for kind, per_method in futures.items():
        for name, pending in per_method.items():
            rows = [f.result() for f in pending]
            details.setdefault(name, {})[kind] = {k: np.array([r[k] for r in rows]) / r_k for k, r_k in scale.items()}
    results = {name: {col: {"geo": v["geo_q"] + v["geo_c"], "st": v["st_q"] + v["st_c"]}
                      for col, v in cols.items()} for name, cols in details.items()}
    return results, details


def transfer_columns(test: EvalSet) -> list[str]:
    """The transfer columns of the kinds evaluated that have tuples; InputError if there are none
    (checked before any work)."""
    data = test.data
    columns = [c for c in TRANSFER_COLUMNS
               if c in data.index["transfer"] and all(k in test.kinds for k in data.column_kinds(c))]
    columns = [c for c in columns if data.transfer_tuples(c)]
    if not columns:
        raise InputError(f"{data.root}: no edit-transfer tuples for the kinds evaluated ({', '.join(test.kinds)})")
    return columns


def evaluate_transfer(test: EvalSet, methods: Methods, radius: Radius, limit: int | None, batch_size: int,
                      progress: bool, pool: DistancePool) -> Units:
    from tqdm import tqdm

    data = test.data
    columns = transfer_columns(test)
    units: Units = {}
    for column in tqdm(columns, desc="transfer", disable=not progress):
        ab_kind, cd_kind = data.column_kinds(column)
        tuples = data.transfer_tuples(column)[:limit]
        if not tuples:
            continue
        a, b = ([data.load(ab_kind, t[i]) for t in tuples] for i in (0, 1))
        c, d = ([data.load(cd_kind, t[i]) for t in tuples] for i in (2, 3))
        outputs = {IDENTITY: c}
        for name, model in methods.structurenet.items():
            za, zb, zc = (structurenet_encode(model, x, batch_size) for x in (a, b, c))
            outputs[name] = structurenet_decode(model, zb - za + zc, batch_size)
        for name, model in methods.structedit.items():
            outputs[name] = structedit_apply(model, c, a, b, batch_size)
        for name, shapes in outputs.items():
            geo, st, _ = pool.distances(d, shapes)
            units.setdefault(name, {})[column] = {"geo": geo / radius.geo, "st": st / radius.st}
    if not units:
        raise InputError("the data has no edit-transfer tuples")
    return units


# ----------------------------------------------------------------------------------- the tables


COLUMN_TITLES = {"chair->sofa": "chair→sofa", "chair->stool": "chair→stool"}


def markdown_table(results: Results, rows: Sequence[tuple[str, str]], cell: Callable[[dict], str]) -> str:
    """rows: (metric label, metric key) blocks; one line per method under each block."""
    columns = list(next(iter(results.values())))
    lines = ["| metric | method | " + " | ".join(COLUMN_TITLES.get(c, c) for c in columns) + " |",
             "|---|---|" + "---:|" * len(columns)]
    for label, key in rows:
        for n, (method, cols) in enumerate(results.items()):
            values = " | ".join(cell(cols[c], key) if c in cols else "" for c in columns)
            lines.append(f"| {label if n == 0 else ''} | {method} | {values} |")
    return "\n".join(lines)


def tables(task: str, results: Results, details: Results | None, radius: Radius | None, radius_text: str = "") -> str:
    """The markdown of a task laid out like the paper's table (``radius_text`` replaces the radius)."""
    def number(cell: dict, key: str) -> str:
        if cell["n"] < 2:  # one unit: no spread to show
            return f"{cell[key]:.3f}"
        lo, hi = cell[f"{key}_ci"]
        return f"{cell[key]:.3f} ({lo:.3f}–{hi:.3f})"

    if task == "recon":
        body = markdown_table(results, [("E_r^geo", "geo"), ("E_r^st", "st")], number)
        title = "Edit reconstruction (Table 1): E_r, lower is better"
    elif task == "transfer":
        body = markdown_table(results, [("E_t^geo", "geo"), ("E_t^st", "st")], number)
        title = "Edit transfer (Table 3): E_t, lower is better"
    else:
        body = markdown_table(results, [("E_qc^geo", "geo"), ("E_qc^st", "st")], number)
        title = "Edit generation (Table 2): E_qc = E_q + E_c, lower is better"

        def qc(cell: dict, key: str) -> str:
            return f"{cell[key + '_q']:.3f} / {cell[key + '_c']:.3f} / {cell[key + '_q'] + cell[key + '_c']:.3f}"

        body += "\n\nE_q / E_c / E_qc (as the supplementary):\n\n"
        body += markdown_table(details, [("geo", "geo"), ("st", "st")], qc)
    units = ", ".join(f"{c} {cell['n']}" for c, cell in next(iter(results.values())).items() if c != "avg")
    unit = "tuples" if task == "transfer" else "sources"
    return (f"{title}; {radius_text or radius.text()}; mean (bootstrap 95% interval) over {unit}: {units}\n\n{body}\n")


def order_methods(results: Results) -> Results:
    """Identity, then StructureNet (all sigmas), then StructEdit, as the paper's tables."""
    def rank(name: str) -> int:
        return 0 if name == IDENTITY else 1 if name.startswith("StructureNet") else 2

    return {k: results[k] for k in sorted(results, key=lambda n: (rank(n), list(results).index(n)))}


# ------------------------------------------------------------------------------------------ main


def run(args: argparse.Namespace) -> tuple[Results, str]:
    """Evaluate one task; returns the JSON results and the markdown tables."""
    from .cli_util import resolve_device

    from .datasets import SynthDataset, is_synth_folder

    device = resolve_device(args.device)
    if not is_synth_folder(args.data):
        return run_structurenet_folder(args, device)

    if args.neighborhood != "geo":
        raise InputError(f"{args.data}: a `structedit synth` folder has its own neighbourhoods (the variants of a "
                         "source); --neighborhood is for StructureNet folders")
    data = SynthDataset(args.data, "test", kinds=args.kinds)
    test = EvalSet.from_data(data, data.kinds, args.neighbors, args.seed)
    if not any(test.sources.values()):
        raise InputError(f"{args.data}: the test split has no shapes of the kinds evaluated")
    if args.task == "transfer":
        transfer_columns(test)
    methods = load_models(args.model or default_models(args.task), device, args.debias)
    convert_for(data, methods)  # a model of another vocabulary than the synthetic shapes': an error, not numbers
    units, details, radius = evaluate_set(args, test, methods)
    results = order_methods(summarize(units, args.bootstrap, args.seed))
    details = details and order_methods(summarize(details, args.bootstrap, args.seed))
    return results, tables(args.task, results, details, radius)


def evaluate_set(args: argparse.Namespace, test: EvalSet, methods: Methods) -> tuple[Units, Units | None, Radius]:
    """r_N and the task's per-unit values on one evaluation set."""
    import torch

    progress = not args.quiet
    pool = DistancePool(args.workers)
    try:
        with torch.no_grad():
            radius = neighborhood_radius(test, args.radius_sources, progress, pool)
            details = None
            if args.task == "recon":
                units = evaluate_recon(test, methods, radius, args.limit, args.batch_size, progress, pool)
            elif args.task == "generate":
                units, details = evaluate_generate(test, methods, radius, args.limit, args.samples, args.sigmas,
                                                   args.batch_size, args.seed, progress, pool)
            else:
                units = evaluate_transfer(test, methods, radius, args.limit, args.batch_size, progress, pool)
    finally:
        pool.close()
    return units, details, radius


def run_structurenet_folder(args: argparse.Namespace, device) -> tuple[Results, str]:
    """The PartNet protocol on each category of a StructureNet folder (see the module docstring)."""
    from .datasets import StructureNetDataset, structurenet_folders

    if args.task == "transfer":
        raise InputError(f"{args.data}: --task transfer needs a `structedit synth` folder (its tuples)")
    categories = list(structurenet_folders(args.data))
    if args.kinds:  # a category's root label names its folder too: storage_furniture, storagefurniture_hier
        kinds = [k if k in categories else k.replace("_", "") for k in args.kinds]
        missing = [k for k, f in zip(args.kinds, kinds) if f not in categories]
        if missing:
            raise InputError(f"{args.data}: no {missing[0]}_hier folder (found: {', '.join(categories)})")
        categories = kinds
    if args.model and len(categories) > 1:
        raise InputError("--model serves one category: name it with --kinds")
    units: Units = {}
    details: Units = {}
    radii = []
    for category in categories:
        names = args.model or real_models(args.task, category)
        if names is None:
            print(f"note: no bundled real-structure models for {category}; skipped", file=sys.stderr)
            continue
        methods = load_models(names, device, args.debias)
        data = StructureNetDataset(args.data, "test", categories=[category])
        data = convert_for(data, methods)
        test = EvalSet.from_knn(data, category, args.neighbors, args.seed, args.neighbor_points, not args.quiet,
                                args.neighborhood, args.workers)
        u, d, radius = evaluate_set(args, test, methods)
        for into, part in ((units, u), (details, d or {})):
            for method, columns in part.items():
                into.setdefault(method, {}).update(columns)
        radii.append(f"{category}: {radius.text()}")
    if not units:
        raise InputError(f"{args.data}: no category with bundled real-structure models ({', '.join(categories)}); "
                         "pass --model")
    results = order_methods(summarize(units, args.bootstrap, args.seed))
    details = order_methods(summarize(details, args.bootstrap, args.seed)) if details else None
    return results, tables(args.task, results, details, None, "; ".join(radii))


def real_models(task: str, category: str) -> list[str] | None:
    """The bundled real-structure models of a category (a ``<cat>_hier`` folder's ``<cat>``) for a
    task, or None if there are none. They are named by the importer's category (``storage`` for
    ``storagefurniture_hier``)."""
    from .pretrained import resolve_checkpoint
    from .shapeassembly.importer import FOLDERS

    category = {folder.removesuffix("_hier"): name for name, folder in FOLDERS.items()}.get(category, category)
    names = [f"real_{category}_{name}" for name in DEFAULT_MODELS[task]]
    try:
        for name in names:
            resolve_checkpoint(name)
    except OSError:
        return None
    return names


def convert_for(data, methods: Methods):
    """``data`` itself when its taxonomy is the models', else a view converting its shapes."""
    from .vocabulary import coarsen_chair

    wanted = {m.taxonomy.name for group in (methods.structedit, methods.structurenet) for m in group.values()}
    if len(wanted) != 1:
        raise InputError(f"the models use different taxonomies ({', '.join(sorted(wanted))})")
    wanted_name, have = wanted.pop(), data.taxonomy.name
    if wanted_name == have:
        return data
    if (have, wanted_name) == ("partnet_chair", "synthetic"):
        return ConvertedShapes(data, coarsen_chair)
    raise InputError(f"the models use the {wanted_name} taxonomy, the data {have}: no conversion between them")


class ConvertedShapes:
    """A dataset view whose ``load`` returns ``convert(shape)`` (cached); the ids are those that convert."""

    def __init__(self, data, convert: Callable):
        from .shape import ShapeError

        self.data, self.kinds = data, data.kinds
        self._cache: dict[tuple[str, str], object] = {}
        self._ids: dict[str, list[str]] = {}
        for kind in data.kinds:
            self._ids[kind] = []
            for i in data.ids(kind):
                try:
                    self._cache[(kind, i)] = convert(data.load(kind, i))
                except ShapeError as e:
                    print(f"note: {i} left out ({e})", file=sys.stderr)
                    continue
                self._ids[kind].append(i)
        self.taxonomy = next(iter(self._cache.values())).taxonomy if self._cache else data.taxonomy

    def ids(self, kind: str | None = None) -> list[str]:
        return list(self._ids[kind or self.kinds[0]])

    def load(self, kind: str, id: str):
        return self._cache[(kind, id)]

    def shapes(self, kind: str | None = None) -> list:
        return [self.load(kind or self.kinds[0], i) for i in self.ids(kind)]


def main(argv: Sequence[str]) -> int:
    argv = list(argv)
    task = _task_of(argv)
    if task in DELEGATED:
        rest = _without_task(argv)
        return int(importlib.import_module(DELEGATED[task]).main(rest) or 0)
    args = build_parser().parse_args(argv)
    from .cli_util import check_outside, check_spares_inputs

    check_outside(args.data, json=args.json)
    check_spares_inputs([m for m in args.model or [] if Path(m).is_file()], json=args.json)
    for name in ("limit", "neighbors", "samples", "radius_sources", "batch_size", "workers", "bootstrap"):
        value = getattr(args, name)
        if value is not None and value < 1:
            raise InputError(f"--{name.replace('_', '-')} must be at least 1")
    if args.threads:
        import torch

        torch.set_num_threads(args.threads)
    results, markdown = run(args)
    from .atomic import atomic_write_text

    Path(args.json).parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(args.json, json.dumps(results, indent=2) + "\n")
    print(markdown)
    return 0


def _task_of(argv: list[str]) -> str | None:
    for i, a in enumerate(argv):
        if a == "--task" and i + 1 < len(argv):
            return argv[i + 1]
        if a.startswith("--task="):
            return a.split("=", 1)[1]
    return None


def _without_task(argv: list[str]) -> list[str]:
    out, skip = [], False
    for i, a in enumerate(argv):
        if skip:
            skip = False
            continue
        if a == "--task":
            skip = True
            continue
        if a.startswith("--task="):
            continue
        out.append(a)
    return out


if __name__ == "__main__":
    from .cli_util import run_cli

    sys.exit(run_cli("structedit evaluate", main))

"""Floating parts in edited clouds with and without the contact step, how far it moves boxes, and
E_t with and without it on the synthetic transfer benchmark.

1. Floating parts (``edit_clouds.floating_parts``: no point within 2.5x the input's spacing, the
   median nearest-neighbour distance, of a point of another part) over every edit of
   ``EditPipeline.generate(cloud, n=8)`` on real-like clouds (``edit_clouds``: scan-like clouds of
   synthetic test sources, the real PartNet chair; ``real_inputs.mesh_furniture``: chairs, stools
   and sofas built as meshes and sampled, unlike the training data), the same deltas applied with
   and without the step; the unedited segmented source for reference; with the step also over the
   parts that do not float in the source, and the added parts the step dropped. Per data source;
   the parts that still float, by kind (``KINDS``: added, kept and moved by the edit, kept as it
   was, floating in the source already, a segmentation crumb of under 30 points).
2. Box moves of the step (unit-sphere units): per edit the largest and the mean centre shift of a
   leaf and the largest size change; contacts enforced and left open.
3. E_t (``structedit evaluate --task transfer``'s protocol, its code): StructEdit's transfer of
   A -> B onto C, the edited shape with and without ``hold_contacts``, geo and structural distance
   to D over r_N (here from ``--radius-sources`` sources per kind), per column; Identity for scale.

With ``--furniture DIR``, also tables and cabinets of the furniture world's test split (clouds drawn
from their ``<cat>_geo`` sets, any yaw), routed by the pipeline to their own segmenter and editors.
Those sets hold 1,000 points per part, so a 10,000-point cloud repeats a large part's points up to
nine times, separated only by the noise: its median spacing, the test's unit, shrinks to the noise
and parts float in the unedited source. With ``--furniture-meshes K`` the first K held-out chairs,
tables and cabinets of that set are rebuilt from the generator as meshes and sampled as a user's mesh
file is (``real_inputs.furniture_world_meshes``): no repeats, the spacing a real mesh gives.

``python benchmarks/contact.py [--clouds 6] [--points 10000] [--meshes 9] [--tuples 60] [--radius-sources 20]
[--furniture /work/data/furniture --per-category 6] [--furniture-meshes 8] [--floating-only]``
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from edit_clouds import floating_labels, floating_parts, real_chair, scan_like_clouds  # noqa: E402
from real_inputs import furniture_world_meshes, mesh_furniture  # noqa: E402
from results import append_result  # noqa: E402


KINDS = ("added", "kept, moved or resized by the edit", "kept, left as it was by the edit",
         "kept, floating in the source", "kept, under 30 points in the source")


def floating_table(clouds, n_edits: int, seed: int) -> tuple[str, str, list]:
    """Markdown rows of floating parts per data source, the floating parts of the edits with the
    step by kind (``KINDS``), and every contact report. Clouds are edited with ``force`` (a cloud
    the recogniser refuses is edited all the same, so the set of clouds does not depend on it)."""
    import warnings

    from pipeline import EditPipeline
    from pipeline.backproject import apply_delta_tracked, point_spacing

    on = EditPipeline.from_pretrained(force=True)
    off = EditPipeline(on.segmenter, on.editor, contact=False, force=True)
    counts: dict[str, np.ndarray] = {}
    kinds: dict[str, dict[str, int]] = {}
    reports = []
    for name, points in clouds:
        group = name.split("/")[0]
        spacing = point_spacing(points)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            source = on.segment(points, seed)
            deltas = on.propose_deltas(source.shape, n_edits, seed)
            with_step = on.apply(source, deltas, seed)
            without = off.apply(source, deltas, seed)
        c = counts.setdefault(group, np.zeros(9, dtype=np.int64))
        kept = source.cloud.points  # the input's less the points left out (strays)
        c[0:2] += floating_parts(kept, source.point_part, spacing)
        floating_in_source = floating_labels(kept, source.point_part, spacing)
        size = np.bincount(source.point_part, minlength=source.shape.num_nodes())
        for a, b, report, delta in zip(without.clouds, with_step.clouds, with_step.contacts, deltas):
            c[2:4] += floating_parts(a.points, a.properties["part"], spacing)
            c[4:6] += floating_parts(b.points, b.properties["part"], spacing)
            edited, node_map = apply_delta_tracked(source.shape, delta)  # before the step
            # (an older tree's report has no node map: it drops nothing, so the delta's is the same)
            came_from = {e: k for k, e in getattr(report, "node_map", node_map).items()}
            labels = np.unique(b.properties["part"])
            sound = [k for k in labels if came_from.get(int(k)) not in floating_in_source]
            floating = floating_labels(b.points, b.properties["part"], spacing)
            c[6:8] += (len(set(sound) & floating), len(sound))
            c[8] += len(getattr(report, "dropped", ()))
            for k in floating:
                kind = _kind(source.shape, edited, node_map, came_from.get(int(k)), floating_in_source, size)
                tally = kinds.setdefault(group, dict.fromkeys(KINDS, 0))
                tally[kind] += 1
        reports += with_step.contacts
        print(f"{name}: floating source {c[0]}/{c[1]}, edits without {c[2]}/{c[3]}, with {c[4]}/{c[5]}", flush=True)
    rows = ["| data | clouds | source | edits, no contact step | edits, contact step | edits, contact step, "
            "parts not floating in the source | added parts dropped |", "|---|---|---|---|---|---|---|"]
    total = sum(counts.values())
    for group, c in [*counts.items(), ("all", total)]:
        n = sum(1 for name, _ in clouds if group == "all" or name.startswith(group + "/"))
        rows.append(f"| {group} | {n} | " + " | ".join(f"{100 * c[k] / max(c[k + 1], 1):.1f}% ({c[k]}/{c[k + 1]})"
                                                      for k in (0, 2, 4, 6)) + f" | {c[8]} |")
    by_kind = ["| data | " + " | ".join(KINDS) + " |", "|---" * (len(KINDS) + 1) + "|"]
    for group in counts:
        tally = kinds.get(group, dict.fromkeys(KINDS, 0))
        by_kind.append(f"| {group} | " + " | ".join(str(tally[k]) for k in KINDS) + " |")
    by_kind.append("| all | " + " | ".join(str(sum(t[k] for t in kinds.values())) for k in KINDS) + " |")
    return "\n".join(rows), "\n".join(by_kind), reports


def _kind(source, edited, node_map, origin, floating_in_source, size) -> str:
    """Which of ``KINDS`` a floating part of an edit is: ``origin`` its source node (None: added)."""
    if origin is None or not source.parts()[origin].is_leaf:
        return KINDS[0]
    if origin in floating_in_source:
        return KINDS[3]
    if size[origin] < 30:
        return KINDS[4]
    change = np.abs(edited.parts()[node_map[origin]].box[:6] - source.parts()[origin].box[:6]).max()
    return KINDS[1] if change > 0.01 else KINDS[2]


def moves_table(reports) -> str:
    def stats(values):
        v = np.asarray(values)
        return f"{v.mean():.3f} | {np.median(v):.3f} | {np.percentile(v, 95):.3f} | {v.max():.3f}"

    rows = ["| per edit (unit-sphere units) | mean | median | 95th pct | max |", "|---|---|---|---|---|",
            f"| largest leaf centre shift | {stats([r.max_shift for r in reports])} |",
            f"| mean leaf centre shift | {stats([r.mean_shift for r in reports])} |",
            f"| largest size change | {stats([r.max_resize for r in reports])} |",
            f"| contacts enforced | {stats([r.contacts for r in reports])} |",
            f"| contacts open before | {stats([r.open_before for r in reports])} |",
            f"| contacts open after | {stats([r.open_after for r in reports])} |",
            f"| pairs released (closing them moved a leaf by more than MAX_CHANGE) | "
            f"{stats([getattr(r, 'released', 0) for r in reports])} |",
            f"| leaves that kept their sizes (closing their pairs grew or shrank them beyond MAX_GROWTH) | "
            f"{stats([getattr(r, 'frozen', 0) for r in reports])} |",
            f"| step declined (still beyond a repair after releasing) | "
            f"{sum(getattr(r, 'declined', False) for r in reports)} of {len(reports)} edits | | | |"]
    return "\n".join(rows)


def transfer_table(data_dir: str, tuples: int, radius_sources: int, seed: int) -> str:
    import torch

    from pipeline.backproject import apply_delta_tracked
    from structedit.contact import hold_contacts
    from structedit.datasets import SynthDataset
    from structedit.delta import compute_delta
    from structedit.evaluate import TRANSFER_COLUMNS, DistancePool, EvalSet, chunks, neighborhood_radius
    from structedit.model_structedit import StructEdit

    data = SynthDataset(data_dir, "test")
    test = EvalSet.from_data(data, data.kinds, 20, seed)
    model = StructEdit.from_pretrained("structedit_vae")
    pool = DistancePool()
    with torch.no_grad():
        radius = neighborhood_radius(test, radius_sources, False, pool)
        rows = ["| column | tuples | Identity geo / st | StructEdit geo / st | StructEdit + contact geo / st |",
                "|---|---|---|---|---|"]
        for column in TRANSFER_COLUMNS:
            ab_kind, cd_kind = data.column_kinds(column)
            chosen = data.transfer_tuples(column)[:tuples]
            a, b = ([data.load(ab_kind, t[i]) for t in chosen] for i in (0, 1))
            c, d = ([data.load(cd_kind, t[i]) for t in chosen] for i in (2, 3))
            plain, held = [], []
            for sl in chunks(len(c), 64):
                z = model.encode_delta(a[sl], [compute_delta(x, y) for x, y in zip(a[sl], b[sl])])
                for shape, delta in zip(c[sl], model.decode_delta(c[sl], z)):
                    edited, node_map = apply_delta_tracked(shape, delta)
                    plain.append(edited)
                    held.append(hold_contacts(shape, edited, node_map)[0])
            cells = []
            for outs in (c, plain, held):
                geo, st, _ = pool.distances(d, outs)
                cells.append(f"{geo.mean() / radius.geo:.3f} / {st.mean() / radius.st:.3f}")
            rows.append(f"| {column} | {len(chosen)} | " + " | ".join(cells) + " |")
            print(rows[-1], flush=True)
    return "\n".join(rows) + f"\n\nr_N from {radius_sources} sources per kind: {radius.text()}"


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--data", default="/work/data/synth")
    p.add_argument("--shared", default="/work/shared", help="the shared folder holding data/real (default /work/shared)")
    p.add_argument("--clouds", type=int, default=6, help="scan-like clouds per kind (default 6)")
    p.add_argument("--points", type=int, default=10_000, help="points per scan-like cloud (default 10000)")
    p.add_argument("--meshes", type=int, default=9, help="mesh chairs (a third as many stools and sofas; default 9)")
    p.add_argument("--edits", type=int, default=8, help="edits per cloud (default 8)")
    p.add_argument("--tuples", type=int, default=60, help="transfer tuples per column (default 60)")
    p.add_argument("--radius-sources", type=int, default=20, help="sources per kind for r_N (default 20)")
    p.add_argument("--furniture", default=None,
                   help="also tables and cabinets: a `structedit synth --family furniture` folder (its test split)")
    p.add_argument("--per-category", type=int, default=6, help="furniture-world tables and cabinets (default 6 each)")
    p.add_argument("--furniture-meshes", type=int, default=0,
                   help="also K held-out chairs, tables and cabinets of the furniture world as sampled meshes (default 0)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--skip-transfer", action="store_true", help="write the section without the E_t table")
    p.add_argument("--floating-only", action="store_true",
                   help="print the floating-part tables only (also for an older tree: PYTHONPATH=that tree)")
    args = p.parse_args(argv)
    import torch

    torch.set_num_threads(1)
    start = time.perf_counter()
    clouds = scan_like_clouds(args.data, args.clouds, args.points, args.seed) + real_chair(args.shared)
    for kind, meshes in mesh_furniture(args.meshes, args.seed).items():  # built meshes, sampled: unlike training
        clouds += [(f"{kind.replace(' ', '_')}/{i}", m.astype(np.float64)) for i, m in enumerate(meshes)]
    if args.furniture:  # tables and cabinets with part meshes, from their <cat>_geo points, at any yaw
        from furniture_routing import structurenet_clouds

        world = structurenet_clouds(args.furniture, args.per_category, args.seed, "geo", args.points)
        clouds += [(f"furniture-world_{kind}/{i}", c) for kind in ("table", "storagefurniture")
                   for i, (_, c) in enumerate(world[kind])]
    for kind, meshes in furniture_world_meshes(args.furniture_meshes).items():  # none when 0
        clouds += [(f"furniture-world-mesh_{kind}/{i}", m.astype(np.float64)) for i, m in enumerate(meshes)]
    floating, by_kind, reports = floating_table(clouds, args.edits, args.seed)
    moves = moves_table(reports)
    if args.floating_only:
        print(f"{floating}\n\nFloating parts of the edits with the step, by kind:\n\n{by_kind}\n\n{moves}")
        return
    transfer = ("not measured (--skip-transfer)" if args.skip_transfer
                else transfer_table(args.data, args.tuples, args.radius_sources, args.seed))
    table = (f"Floating parts (no point within 2.5x the input's spacing of another part), {args.edits} edits per cloud, "
             f"scan-like clouds of {args.points} points (synthetic test sources), the real PartNet chair "
             f"(18,000 points) and mesh furniture built with trimesh, sampled with 10,000 points "
             f"(``real_inputs.mesh_furniture``)"
             + (f", tables and cabinets of {args.furniture} (test split, {args.points} points drawn from their "
                f"``<cat>_geo`` sets of 1,000 points per part, so repeated)"
                if args.furniture else "")
             + (f", {args.furniture_meshes} held-out chairs, tables and cabinets of the furniture world per category "
                f"(``structedit synth --family furniture --sources 300 --seed 1``) rebuilt as meshes, at any yaw, "
                f"sampled with 10,000 points (``real_inputs.furniture_world_meshes``)" if args.furniture_meshes else "")
             + f"; every cloud edited with ``force``:\n\n{floating}\n\n"
             f"The floating parts of the edits with the step, by kind (the source part it came from):\n\n{by_kind}\n\n"
             f"What the contact step moves ({len(reports)} edits):\n\n{moves}\n\n"
             f"E_t (synthetic transfer benchmark, distances to D over r_N):\n\n{transfer}\n\n"
             f"({time.perf_counter() - start:.0f} s)")
    append_result("Contact step: floating parts, box moves, E_t", None, table)


if __name__ == "__main__":
    main()

"""Added and scaled parts: the spacing of their points against the input's, and the share of new
points copied from a real part rather than sampled on a box.

Over every edit of ``EditPipeline.generate(cloud, n=8)`` (contact step on) on real-like clouds
(``edit_clouds``: scan-like clouds of synthetic test sources, the real PartNet chair; with
``--meshes K`` chairs, stools and sofas built as meshes, ``real_inputs.mesh_furniture``; with
``--furniture-meshes K`` K held-out chairs, tables and cabinets of the furniture world rebuilt as
meshes at any yaw, ``real_inputs.furniture_world_meshes``), and of ``EditPipeline.transfer`` of
the examples' pairs onto them:

- spacing: per part of an edited cloud that holds new points (added parts and grown parts), the
  median nearest-neighbour distance among its points over the input's (the same statistic,
  ``point_spacing``, of the whole input); reported as the median ratio and the share of parts
  within +-25%;
- copied: new points of parts filled from a real part (the input's or the example B's) over all
  new points (the rest are sampled on box surfaces).

``python benchmarks/added_parts.py [--clouds 4] [--points 10000] [--meshes 0] [--furniture-meshes 0]``
"""
from __future__ import annotations

import argparse
import sys
import warnings
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from edit_clouds import real_chair, scan_like_clouds  # noqa: E402
from real_inputs import furniture_world_meshes, mesh_furniture  # noqa: E402
from results import append_result  # noqa: E402


def part_spacings(cloud, input_spacing: float) -> list[float]:
    """Spacing ratio of every part of ``cloud`` that holds new points (and at least 10 points)."""
    from pipeline.backproject import point_spacing

    part, new = cloud.properties["part"], cloud.properties["is_new"] == 1
    ratios = []
    for p in np.unique(part[new]):
        mine = part == p
        if mine.sum() >= 10:
            ratios.append(point_spacing(cloud.points[mine]) / input_spacing)
    return ratios


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--data", default="/work/data/synth")
    p.add_argument("--shared", default="/work/shared", help="the shared folder holding data/real (default /work/shared)")
    p.add_argument("--clouds", type=int, default=4, help="scan-like clouds per kind (default 4)")
    p.add_argument("--points", type=int, default=10_000)
    p.add_argument("--meshes", type=int, default=0, help="chairs built as meshes (stools and sofas: a third; default 0)")
    p.add_argument("--furniture-meshes", type=int, default=0,
                   help="held-out furniture-world chairs, tables and cabinets rebuilt as meshes, per category (default 0)")
    p.add_argument("--edits", type=int, default=8)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--label", default="", help="words added to the section's heading (which tree, which weights)")
    args = p.parse_args(argv)
    import torch

    from pipeline import EditPipeline
    from pipeline.backproject import point_spacing
    from structedit.errors import InputError

    def new_stats() -> dict:
        return {"ratios": [], "new": 0, "sampled": 0, "parts": 0, "copied_parts": 0, "skipped": 0}

    torch.set_num_threads(1)
    pipe = EditPipeline.from_pretrained()
    clouds = scan_like_clouds(args.data, args.clouds, args.points, args.seed) + real_chair(args.shared)
    if args.meshes:
        clouds += [(f"{kind}/{i}", m) for kind, meshes in mesh_furniture(args.meshes, args.seed).items()
                   for i, m in enumerate(meshes)]
    clouds += [(f"furniture-world mesh {kind}/{i}", m.astype(np.float64))
               for kind, meshes in furniture_world_meshes(args.furniture_meshes).items() for i, m in enumerate(meshes)]
    examples = [str(HERE.parent / "examples" / n) for n in ("like_a.ply", "like_b.ply")]
    stats: dict[tuple[str, str], dict] = {}
    for name, points in clouds:
        group = name.split("/")[0]
        spacing = point_spacing(points)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            try:
                runs = {"generate": pipe.generate(points, n=args.edits, seed=args.seed)}
            except InputError:  # refused: not recognised as furniture
                stats.setdefault((group, "generate"), new_stats())["skipped"] += 1
                continue
            try:
                runs["transfer"] = pipe.transfer(examples[0], examples[1], points, seed=args.seed)
            except InputError:  # the cloud is taken for another category than the chairs A and B
                stats.setdefault((group, "transfer"), new_stats())["skipped"] += 1
        for mode, result in runs.items():
            s = stats.setdefault((group, mode), new_stats())
            for cloud, summary in zip(result.clouds, result.summaries):
                s["ratios"] += part_spacings(cloud, spacing)
                s["new"] += summary.points_added
                s["sampled"] += summary.points_sampled
                s["parts"] += summary.parts_added
                s["copied_parts"] += summary.parts_copied
        print(name, {k: (len(v["ratios"]), v["new"], v["sampled"]) for k, v in stats.items()}, flush=True)
    rows = ["| data | mode | parts with new points | spacing / input's, median | within +-25% | new points copied "
            "from a real part | added parts copied | clouds skipped |", "|---|---|---|---|---|---|---|---|"]
    for (group, mode), s in stats.items():
        r = np.asarray(s["ratios"])
        within = np.mean((r >= 0.75) & (r <= 1.25)) if len(r) else float("nan")
        copied = 1 - s["sampled"] / max(s["new"], 1)
        median = f"{np.median(r):.2f}" if len(r) else "-"
        rows.append(f"| {group} | {mode} | {len(r)} | {median} | {100 * within:.0f}% | {100 * copied:.1f}% "
                    f"| {s['copied_parts']}/{s['parts']} | {s['skipped']} |")
    table = (f"{args.edits} edits per cloud (generate) and one transfer of examples/like_a.ply -> like_b.ply, on "
             f"scan-like clouds of {args.points} points ({args.clouds} test sources per kind) and the real PartNet "
             f"chair" + (f", {args.meshes} chairs built as meshes (stools and sofas a third)" if args.meshes else "")
             + (f", {args.furniture_meshes} held-out furniture-world meshes per category (any yaw)"
                if args.furniture_meshes else "")
             + "; clouds skipped: the cloud refused (generate), or a transfer refused because the cloud was taken "
             "for another category than the example chairs (a stool read as a table):\n\n" + "\n".join(rows))
    append_result("Added and scaled parts: spacing and copied points" + (f" ({args.label})" if args.label else ""),
                  None, table)


if __name__ == "__main__":
    main()

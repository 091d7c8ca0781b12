"""How often ``--up auto`` finds a cloud's up axis, per data source and category.

Each furniture cloud (y up, as its source holds it) is stood on an axis drawn from the six of
``UP_AXES`` (seeded), as a file with that up axis would hold it, at any yaw, and the bundled
upright model (``segmentation.upright.find_up``, with the furniture segmenter) names the axis of
the six. Reported: the share found, the wrong answers split into upside down and on a side, the
share found when the same cloud comes as a y-up and as a z-up file (the two conventions files come
in, which the model's prior favours; on a random axis the prior is against the truth four times in
six), how often reading the cloud with y up (the default ``--up``) gets ``up_doubt``'s warning (false
alarms on y-up files; z-up files and clouds on the other four axes should be warned), and the time per
cloud. Sources, none of them seen in fitting (the model is fitted on train
splits):
- real PartNet structures of the held-out test split of the ShapeAssembly import (``--sa``), as
  clouds sampled on their part boxes (the evaluation's randomisation);
- the furniture world's test split (``--furniture``), clouds from its ``<cat>_geo`` point sets, and
  its test shapes rebuilt as meshes (``real_inputs.furniture_world_meshes``);
- the synthetic chairs, sofas and stools of a ``structedit synth`` folder's test split (``--synth``,
  scan-like clouds, ``real_inputs.synthetic_test_clouds``);
- chair, stool and sofa meshes built here (``real_inputs.mesh_furniture``) and the real PartNet chair.
``--floor``: every cloud stands on a floor disc first (``floor.with_floor``: what a scan keeps).

``python benchmarks/up_axis.py [--sa /work/data/sa --furniture /work/data/furniture --per-category 30]``
"""
from __future__ import annotations

import argparse
import sys
import time
import warnings
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from furniture_routing import CATEGORY, held_out_structures  # noqa: E402
from real_inputs import furniture_world_meshes, mesh_furniture, real_chair, synthetic_test_clouds  # noqa: E402
from results import append_result, interval  # noqa: E402


def judge(points: np.ndarray, segmenter, model, seed: int) -> tuple[str, str, float, bool]:
    """(axis found, the axis the model alone would name: its best score, before a floor decides; CPU seconds;
    whether reading the cloud with y up, the default, gets a warning: ``upright.up_doubt``)."""
    from segmentation.upright import find_up, up_doubt

    start = time.process_time()
    found, scores = find_up(points, segmenter, model, seed)
    return found, max(scores, key=scores.get), time.process_time() - start, up_doubt("y", found, scores) is not None


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--sa", default="/work/data/sa", help="ShapeAssembly import (StructureNet folder)")
    p.add_argument("--furniture", default="/work/data/furniture", help="`structedit synth --family furniture` folder")
    p.add_argument("--synth", default="/work/data/synth", help="`structedit synth` folder (chairs, sofas, stools)")
    p.add_argument("--per-category", type=int, default=30)
    p.add_argument("--meshes", type=int, default=12, help="built chair meshes (stools and sofas: a third)")
    p.add_argument("--rebuilt", type=int, default=10, help="furniture-world test shapes rebuilt as meshes, per category")
    p.add_argument("--model", default=None, help="an upright model file (default: the bundled one)")
    p.add_argument("--floor", action="store_true", help="a floor disc under every cloud (floor.with_floor)")
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args()
    import torch

    from segmentation.orientation import UP_AXES, up_matrix
    from segmentation.routing import WEIGHTS
    from segmentation.segmenter import PartSegmenter
    from segmentation.upright import CONVENTIONS, DOUBT_SCORE, UprightModel, upright_model_for

    torch.set_num_threads(1)
    warnings.simplefilter("ignore")
    segmenter = PartSegmenter.from_pretrained(WEIGHTS["furniture"])
    model = UprightModel.from_pretrained(args.model) if args.model else upright_model_for(WEIGHTS["furniture"])
    sources: dict[str, list[np.ndarray]] = {}
    sources.update(held_out_structures(args.sa, args.furniture, args.per_category, args.seed))
    for category, clouds in furniture_world_meshes(args.rebuilt, sources=300).items():
        sources[f"furniture world, rebuilt meshes: {CATEGORY.get(category, category)}"] = clouds
    if Path(args.synth).is_dir():
        sources.update(synthetic_test_clouds(args.synth, args.per_category // 3, args.seed))
    sources.update(mesh_furniture(args.meshes, args.seed))
    sources.update(real_chair())
    if args.floor:
        from floor import with_floor

        sources = {name: [np.concatenate([c, with_floor(c, np.random.default_rng([args.seed, i]))])
                          for i, c in enumerate(clouds)] for name, clouds in sources.items()}
    prior_share = float(np.exp(model.log_prior[[UP_AXES.index(a) for a in CONVENTIONS]]).sum())
    rows = ["| source | clouds | stood on a random axis: found [95% interval] (the model alone) | wrong: upside down "
            "/ on a side | as a y-up and a z-up file: found (the model alone) | read with y up, warned: y-up file "
            "(false alarms) / z-up file / other axis | CPU s per cloud |",
            "|---|---|---|---|---|---|---|"]
    totals, alarms = np.zeros(5), np.zeros(3)
    rng = np.random.default_rng(args.seed)
    for name, clouds in sources.items():
        right, two, alone, two_alone, times = [], [], [], [], []
        flipped = sideways = 0
        warned = {"y": 0, "z": 0, "other": [0, 0]}  # other: [warned, clouds stood on neither y nor z]
        for i, points in enumerate(clouds):
            true = UP_AXES[int(rng.integers(len(UP_AXES)))]
            found, model_axis, spent, doubted = judge(points @ up_matrix(true), segmenter, model, i)
            right.append(found == true)
            alone.append(model_axis == true)
            flipped += found != true and found.strip("-") == true.strip("-")
            sideways += found.strip("-") != true.strip("-")
            times.append(spent)
            if true not in CONVENTIONS:
                warned["other"][0] += doubted
                warned["other"][1] += 1
            for convention in CONVENTIONS:  # the same cloud as a y-up and as a z-up file
                found, model_axis, _, doubted = judge(points @ up_matrix(convention), segmenter, model, i)
                two.append(found == convention)
                two_alone.append(model_axis == convention)
                warned[convention] += doubted
        n = len(clouds)
        totals += [n, sum(right), np.mean(two) * n, sum(alone), np.mean(two_alone) * n]
        alarms += [warned["y"], warned["z"], n]
        rows.append(f"| {name} | {n} | {interval(right)} ({np.mean(alone):.2f}) | {flipped} / {sideways} | "
                    f"{interval(two)} ({np.mean(two_alone):.2f}) | {warned['y']} / {warned['z']} / "
                    f"{warned['other'][0]} of {warned['other'][1]} | {np.median(times):.2f} |")
        print(rows[-1], flush=True)
    rows.append(f"\nAll {int(totals[0])} clouds: up axis found {totals[1] / totals[0]:.3f} on a random axis, "
                f"{totals[2] / totals[0]:.3f} as y- and z-up files (the model alone: {totals[3] / totals[0]:.3f} / "
                f"{totals[4] / totals[0]:.3f}; the axis found is the best scored of y and z with a floor under the cloud, "
                "`segmentation.upright.floor_masks`, when either has one). Each cloud stood on a random one of the six axes (seeded) at its source's "
                "yaw (the real structures' and point sets' clouds at any yaw, with the evaluation's noise, outliers, "
                "density gradients and missing regions; meshes: 10,000 area-weighted samples) and as a y-up and a z-up "
                "file, six candidates each time"
                + ("; every cloud on a floor disc (`floor.with_floor`: radius 0.8-1.5x the footprint's half diagonal, "
                   "noise, tilted up to 1 degree)" if args.floor else "") + "; intervals: bootstrap over the "
                "clouds (a cell of a few clouds says little). Model: "
                + (f"`{args.model}`" if args.model else "the bundled `segmentation/weights/upright.pt`")
                + f" on the furniture segmenter, its prior {prior_share:.2f} of files y or z up. Read with y up (the "
                f"default `--up`), `edit_pointcloud` warns when the model puts at most {DOUBT_SCORE} on y "
                f"(`segmentation.upright.up_doubt`): {int(alarms[0])} of {int(alarms[2])} y-up files warned (false "
                f"alarms), {int(alarms[1])} of {int(alarms[2])} z-up files.")
    append_result("Up axis found by `--up auto`, per source and category" + (", clouds on a floor" if args.floor else ""),
                  None, "\n".join(rows))


if __name__ == "__main__":
    main()

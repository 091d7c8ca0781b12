"""When to doubt a named up axis: the rule of ``segmentation.upright.up_doubt``, chosen on TRAIN-split clouds.

``edit_pointcloud`` reads a file with the up axis it is given (``--up``, default y) and warns when the
upright model doubts it. Each candidate rule is scored on train-split clouds of StructureNet folders
(the clouds the upright model was fitted on come from the same splits, other random streams), each
read as a y-up file (the named axis right: a warning is a false alarm) and as a z-up file read with y
(a warning is a hit): ``best``, the model's best axis is not the named one and scores at least t;
``named``, the named axis scores at most t. The rule shipped is the one with no false alarm here that
warns most z-up files; ``benchmarks/up_axis.py`` then reports it on held-out clouds.

``python benchmarks/up_doubt.py [--data /work/data/sa /work/data/furniture_train /work/data/synth_small --clouds 60]``
"""
from __future__ import annotations

import argparse
import sys
import warnings
from pathlib import Path


sys.path.insert(0, str(Path(__file__).parent))
from results import append_result  # noqa: E402

BEST = (0.7, 0.8, 0.9, 0.95)
NAMED = (0.001, 0.003, 0.01, 0.03, 0.05)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--data", nargs="+", default=["/work/data/sa", "/work/data/furniture_train", "/work/data/synth_small"])
    p.add_argument("--clouds", type=int, default=60, help="train-split clouds per folder")
    p.add_argument("--seed", type=int, default=77)
    args = p.parse_args()
    import torch

    from segmentation.evaluate import pick_entries, randomised_clouds
    from segmentation.label_space import load_split
    from segmentation.orientation import up_matrix
    from segmentation.routing import WEIGHTS
    from segmentation.segmenter import PartSegmenter
    from segmentation.upright import DOUBT_SCORE, UP_POINTS, find_up, upright_model_for

    torch.set_num_threads(1)
    warnings.simplefilter("ignore")
    segmenter = PartSegmenter.from_pretrained(WEIGHTS["furniture"])
    model = upright_model_for(WEIGHTS["furniture"])
    runs = {"y": [], "z": []}  # (found, scores) of each cloud as a y-up and as a z-up file, read with y
    for f, folder in enumerate(args.data):
        dataset = load_split(folder, "train")
        entries = pick_entries(dataset, args.clouds, args.seed)
        for i, (_, cloud, _) in enumerate(randomised_clouds(dataset, entries, UP_POINTS, args.seed + f, source="auto")):
            for axis in runs:
                runs[axis].append(find_up(cloud.points @ up_matrix(axis), segmenter, model, seed=i))
        print(f"{folder}: {len(entries)} clouds", flush=True)
    rules = [(f"best axis not y, scored >= {t}", lambda found, s, t=t: found != "y" and s[found] >= t) for t in BEST]
    rules += [(f"y scored <= {t}", lambda found, s, t=t: s["y"] <= t) for t in NAMED]
    n = len(runs["y"])
    rows = ["| rule | y-up files warned (false alarms) | z-up files warned |", "|---|---|---|"]
    for name, rule in rules:
        alarms = sum(rule(*r) for r in runs["y"])
        hits = sum(rule(*r) for r in runs["z"])
        shipped = " (shipped)" if name == f"y scored <= {DOUBT_SCORE}" else ""
        rows.append(f"| {name}{shipped} | {alarms} of {n} | {hits} of {n} ({hits / n:.2f}) |")
        print(rows[-1], flush=True)
    rows.append(f"\nTrain-split clouds ({args.clouds} per folder of {', '.join(args.data)}; the evaluation's "
                "randomisation, 4,096 points, any yaw), each as a y-up and as a z-up file, both read with y up; "
                "the bundled upright model on the furniture segmenter (`find_up`, its floor rule included).")
    append_result("When to doubt a named up axis: rules on train-split clouds", None, "\n".join(rows))


if __name__ == "__main__":
    main()

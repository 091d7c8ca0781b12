"""benchmarks/reproduce_weights.sh: every command parses, every bundled file is rebuilt, and the
replayed runs reach the recorded step counts (a dry run: nothing is trained)."""
import importlib
import os
import shlex
import subprocess
from pathlib import Path

SCRIPT = Path(__file__).resolve().parent.parent / "benchmarks" / "reproduce_weights.sh"
PARSERS = {("structedit", "train"): "structedit.train", ("structedit", "synth"): "structedit.synthetic.cli",
           ("structedit", "import-shapeassembly"): "structedit.shapeassembly.cli",
           ("python", "-m", "segmentation.train"): "segmentation.train",
           ("python", "-m", "segmentation.calibrate"): "segmentation.calibrate",
           ("python", "-m", "segmentation.recogniser"): "segmentation.recogniser",
           ("python", "-m", "segmentation.front"): "segmentation.front",
           ("python", "-m", "segmentation.upright"): "segmentation.upright",
           ("python", "-m", "imaging.train"): "imaging.train"}
BUNDLED = {"structedit/weights/structedit_vae.pt": 16000, "structedit/weights/structedit_ae.pt": 4500,
           "structedit/weights/structurenet_ae.pt": 4000, "structedit/weights/structurenet_vae.pt": 6000,
           "segmentation/weights/segmenter.pt": None, "segmentation/weights/recogniser.pt": None,
           "segmentation/weights/furniture_segmenter.pt": None, "segmentation/weights/furniture_recogniser.pt": None,
           "segmentation/weights/upright.pt": None,
           "imaging/weights/image_encoder.pt": None, "imaging/weights/table_image_encoder.pt": None,
           "imaging/weights/chair_image_encoder.pt": None, "imaging/weights/storage_image_encoder.pt": None,
           **{f"structedit/weights/real_{category}_{model}.pt": 2400 for category in ("chair", "table", "storage")
              for model in ("structedit_vae", "structurenet_ae", "structurenet_vae")}}


def dry_run(tmp_path) -> list[list[str]]:
    env = {**os.environ, "DRY_RUN": "1", "DATA": str(tmp_path / "synth"), "RUNS": str(tmp_path / "runs"),
           "OUT": str(tmp_path / "out")}
    done = subprocess.run(["bash", str(SCRIPT)], env=env, capture_output=True, text=True, check=True)
    assert not (tmp_path / "runs").exists()  # a dry run writes nothing
    return [shlex.split(line[2:]) for line in done.stdout.splitlines() if line.startswith("+ ")]


def test_every_command_parses_and_every_bundled_file_is_rebuilt(tmp_path):
    commands = dry_run(tmp_path)
    steps: dict[str, int] = {}
    written, losses, exported_losses = {}, {}, {}
    for argv in commands:
        if argv[0] == "cp":
            written[argv[2]] = None
        if argv[0] in ("mkdir", "cp"):
            continue
        prefix = next(p for p in PARSERS if tuple(argv[:len(p)]) == p)
        args = importlib.import_module(PARSERS[prefix]).build_parser().parse_args(argv[len(prefix):])
        if prefix == ("structedit", "train"):
            if args.export:
                written[args.export] = steps[args.out]
                exported_losses[args.export] = losses[args.out]
                continue
            end = args.steps if args.stop_after is None else args.stop_after
            if args.resume:
                assert steps[args.out] < end, argv  # each resume starts where the last command stopped
            else:
                # the synthetic-world runs used the cosine schedule, the real-structure runs the default step one
                real = Path(args.out).name.startswith("real_")
                assert args.out not in steps and args.data and (args.schedule == "cosine") != real
            steps[args.out] = end
            losses.setdefault(args.out, dict(args.loss_weights or ()))
        elif prefix[-1] == "import-shapeassembly":
            # chairs in the segmenter's vocabulary (the pipeline's editor), tables and storage in PartNet's
            # and all three in PartNet's for the furniture segmenter
            assert (args.category, args.taxonomy) in {("chair", "synthetic"), ("chair", "partnet"), ("table", "partnet"),
                                                      ("storage", "partnet")}
        elif prefix[-1] in ("segmentation.calibrate", "segmentation.recogniser", "segmentation.front",
                            "segmentation.upright"):
            written[args.out] = None
        elif prefix[-1] == "imaging.train" and args.export:
            written[args.export] = None
    out = tmp_path / "out"
    assert {str(Path(p).relative_to(out)): s for p, s in written.items() if Path(p).is_relative_to(out)} == BUNDLED
    assert commands[1][:2] == ["structedit", "synth"] and "--sources" in commands[1]
    # the loss weights a bundled model was trained with are the ones the script passes
    from structedit.pretrained import load_checkpoint

    from structedit.model_structedit import StructEditConfig
    from structedit.model_structurenet import StructureNetConfig

    repo = SCRIPT.parent.parent
    for path, weights in exported_losses.items():
        data = load_checkpoint(repo / Path(path).relative_to(out))
        defaults = (StructEditConfig if data.get("model_class") == "StructEdit" else StructureNetConfig)().to_dict()
        terms = [k for k in defaults if k.endswith("_weight") and k != "weight_decay"]
        expected = {k: weights.get(k.removesuffix("_weight"), defaults[k]) for k in terms}
        assert {k: data["config"][k] for k in terms} == expected, Path(path).name
    assert sum(Path(p).name.endswith("_structedit_vae.pt") and Path(p).name.startswith("real_")
               for p in exported_losses) == 3

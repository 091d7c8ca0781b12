"""``structedit info FILE``: what a checkpoint is and where it came from.

Prints the model class, the parameter count and dtype, the config, the other stored entries
(class offsets, the target StructureNet, ...) and the provenance (``structedit.provenance``): data
folder and fingerprint, split, seed, steps, schedule, every command with its git commit, and the
parent weights' own record. A file written before provenance existed prints "no provenance
recorded"; nothing is guessed. FILE is a path or a bundled name of ``structedit/weights``
(``structedit_vae``, ...), ``segmentation/weights`` or ``imaging/weights`` (``chair_image_encoder``, ...). ``--json`` prints everything but the tensors as one JSON object.
Loading never runs code (``weights_only``).
"""
from __future__ import annotations

import argparse
import json
import sys
from typing import Any, Sequence

from .provenance import KEY

PACKAGES = ("structedit", "segmentation", "imaging")  # whose weights/ folders hold bundled files
NO_PROVENANCE = ("no provenance recorded in this file (the bundled files without one: the README's weights table "
                 "has their commands)")


def build_parser() -> argparse.ArgumentParser:
    from .cli_util import make_parser

    p = make_parser("structedit info", __doc__.split("\n\n")[0])
    p.add_argument("checkpoint", help="a .pt file or a bundled name of any package (structedit_vae, "
                                      "furniture_segmenter, table_image_encoder, ...)")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of text")
    return p


def describe(data: dict[str, Any]) -> dict[str, Any]:
    """The checkpoint dict without its tensors: model class, parameters, dtype, config, other
    entries (tensors as lists, optimizer/RNG states left out) and the provenance (None if absent)."""
    import torch

    state = data["model"]
    tensors = [v for v in state.values() if isinstance(v, torch.Tensor)]
    dtypes = sorted({str(v.dtype).removeprefix("torch.") for v in tensors if v.is_floating_point()})
    skip = {"model", "config", KEY, "model_class", "format_version", "optimizer", "scheduler", "rng", "generator"}

    def plain(v: Any) -> Any:
        """Tensors, also inside dicts (a front model per category), as lists of rounded numbers."""
        if isinstance(v, torch.Tensor):
            return [round(x, 4) for x in v.flatten().tolist()]
        return {k: plain(x) for k, x in v.items()} if isinstance(v, dict) else v

    other = {k: plain(v) for k, v in data.items() if k not in skip}
    return {"model_class": data.get("model_class"), "format_version": data.get("format_version"),
            "parameters": int(sum(v.numel() for v in tensors)),
            "dtype": ", ".join(dtypes), "config": data["config"], "other": other, KEY: data.get(KEY)}


def _lines(value: Any, indent: str) -> list[str]:
    """A nested dict/list as indented ``key: value`` lines."""
    if isinstance(value, dict):
        out = []
        for k, v in value.items():
            if isinstance(v, (dict, list)) and v:
                out += [f"{indent}{k}:"] + _lines(v, indent + "  ")
            else:
                out.append(f"{indent}{k}: {v}")
        return out
    if isinstance(value, list):
        if all(not isinstance(v, (dict, list)) for v in value):
            return [f"{indent}{value}"]
        out = []
        for i, v in enumerate(value, 1):
            out += [f"{indent}[{i}]"] + _lines(v, indent + "  ")
        return out
    return [f"{indent}{value}"]


def bundled_or_path(name: str):
    """The file ``name`` refers to: a path, else the bundled file of that name in the first of
    ``PACKAGES`` that has one; FileNotFoundError naming every package's bundled files otherwise."""
    from importlib import resources

    from .pretrained import resolve_checkpoint

    for package in PACKAGES:
        try:
            return resolve_checkpoint(name, package)
        except FileNotFoundError:
            continue
    known = sorted(p.name.removesuffix(".pt") for package in PACKAGES
                   for p in (resources.files(package) / "weights").iterdir() if p.name.endswith(".pt"))
    raise FileNotFoundError(f"no checkpoint {name}: not a file and not a bundled name ({', '.join(known)})")


def main(argv: Sequence[str]) -> int:
    args = build_parser().parse_args(list(argv))
    from .pretrained import load_checkpoint

    path = bundled_or_path(args.checkpoint)
    info = describe(load_checkpoint(path))
    if args.json:
        print(json.dumps({"file": str(path), **info}, indent=1, default=str))
        return 0
    lines = [f"file: {path}",
             f"model: {info['model_class']} (format {info['format_version']}), "
             f"{info['parameters']:,} parameters, {info['dtype']}",
             "config:", *_lines(info["config"], "  ")]
    if info["other"]:
        lines += ["other entries:", *_lines(info["other"], "  ")]
    record = info[KEY]
    lines += ["provenance: " + NO_PROVENANCE] if record is None else ["provenance:", *_lines(record, "  ")]
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    from .cli_util import run_cli

    sys.exit(run_cli("structedit info", main))

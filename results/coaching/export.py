#!/usr/bin/env python3
"""Exports a training checkpoint as a policy (weights only): `checkpoint.json` with the replay
buffer left out (`"replay": null`, as `sarcoach` reads a policy) and `model.safetensors`, plus
the training lines `train.jsonl` and a guided learner's `guidance.json` when the checkpoint has
them. Standard library only.

    python3 results/coaching/export.py CHECKPOINT_DIR POLICY_DIR
"""
import json
import shutil
import sys
from pathlib import Path


def main():
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    src, dst = Path(sys.argv[1]), Path(sys.argv[2])
    meta = json.loads((src / "checkpoint.json").read_text())
    meta["replay"] = None
    dst.mkdir(parents=True, exist_ok=True)
    (dst / "checkpoint.json").write_text(json.dumps(meta, indent=2) + "\n")
    shutil.copyfile(src / "model.safetensors", dst / "model.safetensors")
    if (src / "guidance.json").exists():
        shutil.copyfile(src / "guidance.json", dst / "guidance.json")
    lines = src / "train.jsonl"
    if lines.exists():
        kept = [l for l in lines.read_text().splitlines() if l.strip() and json.loads(l)["episode"] < meta["episodes"]]
        (dst / "train.jsonl").write_text("\n".join(kept) + "\n")
    print(f"{dst}: {meta['method']} seed {meta['seed']} after {meta['episodes']} episodes")


if __name__ == "__main__":
    main()

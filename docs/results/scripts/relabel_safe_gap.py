"""Copy a checkpoint with ``c_safe_gap`` added to every stored cost, to go on training with the term on.

    python docs/results/scripts/relabel_safe_gap.py RUN/checkpoints/ckpt_N.json OUT/checkpoints [--rho-sg 5]

Reads the checkpoint (manifest, model, replay buffer), adds ``c_safe_gap`` of each stored next
observation to the stored cost (``sb3_dsach.envs.relabel``; the env's default config with
``rho_sg`` set), and writes model, buffer and a new manifest to OUT. ``train --resume`` with
``--out OUT`` and ``--hyperparams "env_kwargs:dict(config=dict(cost_weights=dict(rho_sg=5.0)))"``
then goes on with one cost definition in the buffer and in the new transitions.
"""

import argparse
import json
import pickle
import shutil
from pathlib import Path

from sb3_dsach.envs.multilane import MultiLaneEnv
from sb3_dsach.envs.relabel import relabel_safe_gap
from sb3_dsach.workflow.checkpoint import _CompactReplayBuffer, _expand_buffer, _sha256, verify_checkpoint


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("manifest")
    parser.add_argument("out_dir")
    parser.add_argument("--rho-sg", type=float, default=5.0)
    args = parser.parse_args()
    info = verify_checkpoint(args.manifest)
    src = Path(args.manifest).parent
    out = Path(args.out_dir)
    out.mkdir(parents=True, exist_ok=True)
    manifest = json.loads(Path(args.manifest).read_text())
    config = MultiLaneEnv.default_config()
    config["cost_weights"]["rho_sg"] = args.rho_sg
    buffer_name = manifest["files"]["replay_buffer"]["name"]
    with open(src / buffer_name, "rb") as handle:
        buffer = _expand_buffer(pickle.load(handle))
    added = relabel_safe_gap(buffer, config)
    size = buffer.buffer_size if buffer.full else buffer.pos
    print(
        f"relabelled {size * buffer.n_envs} transitions of {info.timesteps}-step checkpoint: "
        f"mean c_safe_gap {added[:size].mean():.4f}, > 0 in {(added[:size] > 0).mean():.3f} of them"
    )
    with open(out / buffer_name, "wb") as handle:
        pickle.dump(_CompactReplayBuffer(buffer), handle, protocol=pickle.HIGHEST_PROTOCOL)
    model_name = manifest["files"]["model"]["name"]
    shutil.copyfile(src / model_name, out / model_name)
    for role, name in (("model", model_name), ("replay_buffer", buffer_name)):
        manifest["files"][role] = {
            "name": name,
            "size": (out / name).stat().st_size,
            "sha256": _sha256(out / name),
        }
    manifest["extra"]["relabelled"] = {"from": str(Path(args.manifest).resolve()), "rho_sg": args.rho_sg}
    (out / Path(args.manifest).name).write_text(json.dumps(manifest, indent=2))
    verify_checkpoint(out / Path(args.manifest).name)
    print(f"wrote {out / Path(args.manifest).name}")


if __name__ == "__main__":
    main()

"""Copy a checkpoint with ``c_safe_gap`` added to every stored cost, to go on training with the term on.

    python docs/results/scripts/relabel_safe_gap.py RUN/checkpoints/ckpt_N.json OUT/checkpoints [--rho-sg 5]

Copies the checkpoint (``sb3_dsach.workflow.checkpoint.copy_checkpoint``) and adds ``c_safe_gap``
of each stored next observation to the stored cost on the way (``sb3_dsach.envs.relabel``; the
env's default config with ``rho_sg`` set). ``train --resume`` with ``--out OUT/..`` and
``--hyperparams "env_kwargs:dict(config=dict(cost_weights=dict(rho_sg=5.0)))"`` then goes on with
one cost definition in the buffer and in the new transitions.
"""

import argparse
from pathlib import Path

from sb3_dsach.envs.multilane import MultiLaneEnv
from sb3_dsach.envs.relabel import relabel_safe_gap
from sb3_dsach.workflow.checkpoint import copy_checkpoint


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("manifest")
    parser.add_argument("out_dir")
    parser.add_argument("--rho-sg", type=float, default=5.0)
    args = parser.parse_args()
    config = MultiLaneEnv.default_config()
    config["cost_weights"]["rho_sg"] = args.rho_sg

    def relabel(buffer) -> None:
        added = relabel_safe_gap(buffer, config)
        size = buffer.buffer_size if buffer.full else buffer.pos
        print(
            f"relabelled {size * buffer.n_envs} transitions: mean c_safe_gap "
            f"{added[:size].mean():.4f}, > 0 in {(added[:size] > 0).mean():.3f} of them"
        )

    info = copy_checkpoint(
        args.manifest,
        args.out_dir,
        transform_buffer=relabel,
        extra={"relabelled": {"from": str(Path(args.manifest).resolve()), "rho_sg": args.rho_sg}},
    )
    print(f"wrote {info.manifest_path} ({info.timesteps} steps)")


if __name__ == "__main__":
    main()

"""DistributedDataParallel on two CPU processes (gloo): both ranks end with identical weights."""

from __future__ import annotations

import os
import socket
from pathlib import Path

import cv2
import pytest
import torch
import torch.multiprocessing as mp

from conftest import smooth_thermal_image


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _worker(rank: int, world: int, port: int, cfg_dict: dict, out: str) -> None:
    os.environ.update(MASTER_ADDR="127.0.0.1", MASTER_PORT=str(port), WORLD_SIZE=str(world),
                      RANK=str(rank), LOCAL_RANK=str(rank))
    from tidy.train import config_from_dict, train

    res = train(config_from_dict(cfg_dict), Path(out) / "run", progress=False)
    torch.save({"state": res.model.state_dict(), "losses": res.losses, "step": res.step},
               Path(out) / f"rank{rank}.pt")


@pytest.mark.slow
def test_two_gloo_ranks_identical_weights(tmp_path):
    clean = tmp_path / "clean"
    clean.mkdir()
    for i in range(10):
        cv2.imwrite(str(clean / f"img_{i:03d}.png"), smooth_thermal_image(48, 48, seed=i))
    cfg = {
        "name": "ddp", "max_steps": 4, "threads": 1, "device": "cpu", "log_every": 1, "val_every": 0,
        "ckpt_every_minutes": None, "export_dtype": "float32", "model": {"preset": "tiny"},
        "data": {"clean_dirs": [str(clean)], "crop": 32, "batch_size": 2, "val_crop": 32,
                 "val_max_files": 1, "val_presets": ["gaussian15"], "final_val_full": False,
                 "noise_mix": {"gaussian": 1.0, "stripe8": 1.0}},
    }  # fmt: skip
    mp.spawn(_worker, args=(2, _free_port(), cfg, str(tmp_path)), nprocs=2, join=True)
    r0, r1 = (torch.load(tmp_path / f"rank{r}.pt", weights_only=False) for r in (0, 1))
    assert r0["step"] == r1["step"] == 4
    assert all(torch.equal(r0["state"][k], r1["state"][k]) for k in r0["state"])
    # The ranks trained on different samples (their local losses differ) ...
    assert [v for _, v in r0["losses"]] != [v for _, v in r1["losses"]]
    # ... and the weights moved away from the common initialisation.
    from tidy.model import build_model

    torch.manual_seed(0)
    init = build_model("tiny").state_dict()
    assert any(not torch.equal(init[k], r0["state"][k]) for k in init)
    # Only rank 0 wrote files; the checkpoint records the world size.
    from tidy.train import load_checkpoint

    ck = load_checkpoint(tmp_path / "run" / "last.pt")
    assert ck["world_size"] == 2 and ck["step"] == 4
    assert len([p for p in (tmp_path / "run").iterdir() if p.name.startswith(".")]) == 0

"""Training: typed config, schedule, loss goes down, exact resume, time budget, export, CLI."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import pytest
import torch
import yaml

from conftest import smooth_thermal_image
from tidy.errors import TidyError
from tidy.train import (
    TrainConfig,
    config_from_dict,
    export_weights,
    learning_rate,
    load_checkpoint,
    load_config,
    load_model,
    train,
)

CONFIGS = Path(__file__).resolve().parents[1] / "configs"


@pytest.fixture(scope="module")
def clean_dir(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("clean")
    for i in range(16):
        cv2.imwrite(str(d / f"img_{i:03d}.png"), smooth_thermal_image(64, 64, seed=i))
    return d


def tiny_cfg(clean_dir: Path, **top) -> TrainConfig:
    d = {
        "name": "t", "seed": 0, "max_steps": 12, "threads": 1, "device": "cpu", "log_every": 1,
        "val_every": 0, "ckpt_every_minutes": None, "export_dtype": "float32",
        "model": {"preset": "tiny"},
        "data": {"clean_dirs": [str(clean_dir)], "crop": 32, "batch_size": 2, "val_crop": 32,
                 "val_max_files": 2, "final_val_full": False,
                 "noise_mix": {"gaussian": 1.0, "stripe8": 1.0, "raw16": 1.0}},
        "optim": {"lr": 2e-3, "cosine_steps": 12},
    }  # fmt: skip
    for k, v in top.items():
        if isinstance(v, dict):
            d[k] = {**d.get(k, {}), **v}
        else:
            d[k] = v
    return config_from_dict(d)


def test_unknown_keys_and_types_fail():
    with pytest.raises(TidyError, match=r"unknown key 'lr'; valid keys: name, seed, "):
        config_from_dict({"lr": 1e-3})
    with pytest.raises(TidyError, match=r"optim: unknown key 'momentum'; valid keys: .*grad_clip"):
        config_from_dict({"optim": {"momentum": 0.9}})
    with pytest.raises(TidyError, match="data.crop: expected int"):
        config_from_dict({"data": {"crop": "big"}})
    with pytest.raises(TidyError, match="model.preset 'huge'"):
        config_from_dict({"model": {"preset": "huge"}})
    with pytest.raises(TidyError, match="schedule_clock time needs max_minutes"):
        config_from_dict({"optim": {"schedule_clock": "time"}})
    cfg = config_from_dict({"optim": {"lr": 1, "betas": [0.9, 0.99]}, "max_minutes": 5})
    assert isinstance(cfg.optim.lr, float) and cfg.max_minutes == 5.0


@pytest.mark.parametrize("path", sorted(CONFIGS.glob("*.yaml")), ids=lambda p: p.name)
def test_shipped_configs_load(path):
    import inspect

    from tidy.model import PRESETS, TIDY

    cfg = load_config(path)
    assert cfg.max_steps >= 1 and cfg.model.preset in PRESETS
    valid = set(inspect.signature(TIDY.__init__).parameters) - {"self"}
    assert set(cfg.model.overrides) <= valid  # overrides are model kwargs


def test_paper_recipe_values():
    cfg = load_config(CONFIGS / "train_paper.yaml")
    assert (cfg.max_steps, cfg.data.batch_size, cfg.optim.cosine_steps) == (80000, 8, 40000)
    assert (cfg.optim.lr, cfg.optim.betas, cfg.optim.weight_decay) == (1e-3, [0.9, 0.9], 0.0)
    assert (cfg.loss.lambda_we, cfg.loss.lambda_wdsi, cfg.loss.levels) == (0.2, 0.4, 3)
    assert cfg.model.preset == "paper"


def test_cosine_schedule():
    cfg = config_from_dict({"max_steps": 100, "optim": {"cosine_steps": 50, "lr": 1e-3, "eta_min": 1e-7}})
    assert learning_rate(cfg, 0, 0) == pytest.approx(1e-3)
    assert learning_rate(cfg, 25, 0) == pytest.approx((1e-3 + 1e-7) / 2)
    assert learning_rate(cfg, 50, 0) == pytest.approx(1e-7)
    assert learning_rate(cfg, 90, 0) == pytest.approx(1e-7)  # held at eta_min after the anneal
    t = config_from_dict({"max_minutes": 10, "optim": {"schedule_clock": "time"}})
    assert learning_rate(t, 5, 300.0) == pytest.approx((1e-3 + 1e-7) / 2)
    w = config_from_dict({"optim": {"warmup_steps": 10}})
    assert learning_rate(w, 0, 0) == pytest.approx(1e-4, rel=1e-3)


def test_few_steps_reduce_loss(clean_dir, tmp_path):
    cfg = tiny_cfg(clean_dir, max_steps=25, data={"noise_mix": {"gaussian": 1.0}, "batch_size": 4},
                   optim={"cosine_steps": 25, "lr": 3e-3})
    res = train(cfg, tmp_path / "run", progress=False)
    first = sum(v for _, v in res.losses[:5]) / 5
    last = sum(v for _, v in res.losses[-5:]) / 5
    assert res.step == 25 and len(res.losses) == 25
    assert last < first - 3.0, (first, last)  # PSNR loss is -PSNR (dB): at least 3 dB better
    assert res.val["gaussian15"]["psnr"] > 0 and res.stopped_by == "max_steps"
    v = res.val["stripes"]  # the tracking-aware score beside the image metrics (tidy.tracking_metric)
    assert {"static", "noisy_static", "track_err"} <= set(v)
    assert not v["static"] > 1.0 and not v["noisy_static"] > 1.0  # NaN where an image has no corner


def test_resume_reproduces_uninterrupted_run(clean_dir, tmp_path):
    full = train(tiny_cfg(clean_dir), tmp_path / "full", progress=False)
    half = train(tiny_cfg(clean_dir, max_steps=6), tmp_path / "half", progress=False)
    assert half.step == 6
    ck = load_checkpoint(tmp_path / "half" / "last.pt")
    assert ck["step"] == 6 and ck["preset"] == "tiny" and ck["config"]["max_steps"] == 6
    assert ck["data"]["files_train"] + ck["data"]["files_held_out"] == 16 and ck["git"]
    assert set(ck["val"]) >= {"gaussian15", "stripes", "indoor_severe", "mean"}
    resumed = train(tiny_cfg(clean_dir), tmp_path / "half", resume=tmp_path / "half" / "last.pt", progress=False)
    assert resumed.step == 12 and [s for s, _ in resumed.losses] == list(range(7, 13))
    assert resumed.losses == full.losses[6:]  # same loss trajectory, bit for bit
    a, b = full.model.state_dict(), resumed.model.state_dict()
    assert all(torch.equal(a[k], b[k]) for k in a)
    events = [json.loads(line)["event"] for line in (tmp_path / "half" / "log.jsonl").read_text().splitlines()]
    assert events.count("end") == 2


def test_resume_rejects_other_model(clean_dir, tmp_path):
    train(tiny_cfg(clean_dir, max_steps=2), tmp_path / "r", progress=False)
    other = tiny_cfg(clean_dir, model={"preset": "tiny", "overrides": {"film": False}})
    with pytest.raises(TidyError, match="does not match the config"):
        train(other, tmp_path / "r2", resume=tmp_path / "r" / "last.pt", progress=False)
    (tmp_path / "junk.pt").write_bytes(b"not a checkpoint")
    with pytest.raises(TidyError, match="cannot read checkpoint"):
        load_checkpoint(tmp_path / "junk.pt")


def test_init_from_starts_from_the_weights_with_a_fresh_schedule(clean_dir, tmp_path):
    first = train(tiny_cfg(clean_dir, max_steps=4), tmp_path / "a", progress=False)
    from tidy.model import build_model
    from tidy.train.loop import _init_weights

    m = build_model("tiny")
    _init_weights(m, "tiny", tmp_path / "a" / "weights.pt")
    a, b = first.model.state_dict(), m.state_dict()
    assert all(torch.equal(a[k], b[k]) for k in a)  # exactly the stage-1 weights
    ft = train(tiny_cfg(clean_dir, max_steps=3, model={"init_from": str(tmp_path / "a" / "last.pt")}),
               tmp_path / "b", progress=False)
    assert ft.step == 3 and [s for s, _ in ft.losses] == [1, 2, 3]  # steps and schedule start fresh
    other = tiny_cfg(clean_dir, max_steps=1, model={"overrides": {"film": False},
                                                     "init_from": str(tmp_path / "a" / "weights.pt")})
    with pytest.raises(TidyError, match="init_from weights are tiny"):
        train(other, tmp_path / "c", progress=False)


def test_time_budget_stops_and_saves(clean_dir, tmp_path):
    cfg = tiny_cfg(clean_dir, max_steps=100000, max_minutes=0.002, optim={"schedule_clock": "time"})
    res = train(cfg, tmp_path / "tb", progress=False)
    assert res.stopped_by == "max_minutes" and 0 < res.step < 100000
    assert load_checkpoint(tmp_path / "tb" / "last.pt")["step"] == res.step
    assert (tmp_path / "tb" / "weights.pt").is_file() and (tmp_path / "tb" / "val.json").is_file()


def test_weights_export_roundtrip(clean_dir, tmp_path):
    res = train(tiny_cfg(clean_dir, max_steps=3), tmp_path / "w", progress=False)
    x = torch.rand(1, 1, 37, 45)
    ref = res.model.eval()(x)
    m32, meta = load_model(tmp_path / "w" / "weights.pt")
    assert meta["preset"] == "tiny" and meta["step"] == 3 and meta["format"] == "tidy-weights-v1"
    assert meta["data"]["split_rule"].startswith("held out iff")
    assert torch.equal(m32(x), ref)
    p16 = export_weights(tmp_path / "w" / "last.pt", tmp_path / "w16.pt", dtype="float16")
    m16, _ = load_model(p16)
    assert (m16(x) - ref).abs().max() < 2e-2
    mck, _ = load_model(tmp_path / "w" / "last.pt")  # a full checkpoint loads too
    assert torch.equal(mck(x), ref)
    assert p16.stat().st_size < (tmp_path / "w" / "last.pt").stat().st_size


def test_cli_train(clean_dir, tmp_path, capsys):
    from tidy.cli import main

    cfg = tiny_cfg(clean_dir).to_dict()
    path = tmp_path / "c.yaml"
    path.write_text(yaml.safe_dump(cfg))
    rc = main(["train", "--config", str(path), "--out", str(tmp_path / "o"), "--max-steps", "3", "--no-progress"])
    assert rc == 0 and load_checkpoint(tmp_path / "o" / "last.pt")["step"] == 3
    assert "mean held-out PSNR" in capsys.readouterr().out
    bad = tmp_path / "bad.yaml"
    bad.write_text("optim: {lr: 1e-3, nesterov: true}\n")
    assert main(["train", "--config", str(bad)]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "nesterov" in err[0] and "valid keys" in err[0]


def test_ablation_configs_differ_only_in_their_component():
    base = load_config(CONFIGS / "train_ablation_full.yaml").to_dict()
    expected = {
        "nodwt": {("model", "overrides"): {"dwt_levels": 0}},
        "nofilm": {("model", "overrides"): {"film": False}},
        "nowe": {("loss", "lambda_we"): 0.0},
        "nowdsi": {("loss", "lambda_wdsi"): 0.0},
    }
    for name, changes in expected.items():
        d = load_config(CONFIGS / f"train_ablation_{name}.yaml").to_dict()
        assert d.pop("name") == f"ablation_{name}"
        ref = {k: (dict(v) if isinstance(v, dict) else v) for k, v in base.items() if k != "name"}
        for (sec, key), value in changes.items():
            assert d[sec][key] == value
            ref[sec][key] = value
        assert d == ref


def test_sigterm_saves_cleanly(clean_dir, tmp_path):
    import os
    import signal
    import threading

    done = threading.Event()
    previous = signal.signal(signal.SIGTERM, lambda *a: None)  # a signal before train() starts is harmless

    def keep_signalling():  # until train() has installed its handler and returned
        while not done.wait(0.3):
            os.kill(os.getpid(), signal.SIGTERM)

    t = threading.Thread(target=keep_signalling, daemon=True)
    try:
        t.start()
        res = train(tiny_cfg(clean_dir, max_steps=100000), tmp_path / "sig", progress=False)
    finally:
        done.set()
        t.join()
        signal.signal(signal.SIGTERM, previous)
    assert res.stopped_by == "signal" and 0 < res.step < 100000
    assert load_checkpoint(tmp_path / "sig" / "last.pt")["step"] == res.step
    assert (tmp_path / "sig" / "weights.pt").is_file()

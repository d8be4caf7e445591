"""The benchmark script runs in quick mode and writes every row (no timing is asserted)."""

from __future__ import annotations

import json
import subprocess
import sys

from support import ROOT


def test_benchmark_quick_mode_writes_every_row(tmp_path):
    out = tmp_path / "bench.json"
    done = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "bench_controllers.py"), "--quick",
                           "--json", str(out)], check=False, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    result = json.loads(out.read_text())
    assert result["quick"] is True and result["machine"]["cores"] >= 1
    rows = {(r["group"], r["system"], r["what"]) for r in result["rows"]}
    chains = {f"chain{n}-{s}" for n in (2, 4, 8, 16, 32) for s in ("base", "half")}
    systems = {"acrobot", "pendubot", "gymnast"} | chains
    for system in systems:
        for controller in ("CollocatedPFL", "NonCollocatedPFL", "LQR", "Supervisor"):
            assert ("latency", system, controller) in rows, (system, controller)
        assert ("floor", system, "crba + nonLinearEffects") in rows
    groups = {r["group"] for r in result["rows"]}
    assert {"import", "load", "floor", "latency", "ratio", "simulation", "compiled", "batch", "drake",
            "planning"} <= groups
    for r in result["rows"]:
        if r["group"] != "drake":
            assert r["value"] > 0, r
    assert "CollocatedPFL" in done.stdout and "machine:" in done.stdout


def test_breakdown_quick_mode_prints_every_piece():
    done = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "breakdown.py"), "--quick"],
                          check=False, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    sections = done.stdout.split("\n\n")
    titles = ("Acrobot CollocatedPFL call", "Single swing-up, per 1 ms step", "Batched swing-up, per 1 ms step")
    for title in titles:
        section = next(s for s in sections if title in s)
        assert "the rest" in section and ("pin.aba" in section or "pin.crba" in section), section


def test_the_realaigym_benchmark_quick_mode_writes_every_entry(tmp_path):
    out = tmp_path / "rg.json"
    done = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "realaigym.py"), "--quick", "--json", str(out),
                           "--figures", str(tmp_path / "figures")], capture_output=True, text=True, timeout=900)
    assert done.returncode == 0, done.stderr
    entries = json.loads(out.read_text())
    assert {(e["robot"], e["method"]) for e in entries} >= {("acrobot", "optimized (TVLQR)"),
                                                           ("pendubot", "energy (collocated)")}
    assert "History SAC (published)" in done.stdout and "refused" in done.stdout  # the pendubot's noncollocated
    assert len(list((tmp_path / "figures").glob("*.png"))) == sum(not e["note"] for e in entries)

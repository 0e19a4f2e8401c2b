"""The reproduction pipeline runs end to end and reports our numbers beside the paper's."""
import csv

import pytest

import studies.reproduce_paper as rp


def test_reproduction_pipeline_tiny(tmp_path, monkeypatch):
    tiny = {"seeds": [0, 1], "sweep_seeds": [0], "duration": 0.4, "sweep_points": 3,
            "map_points": 2, "map_speeds": [250.0], "dts": [rp.PAPER_DT, rp.DEFAULT_DT]}
    monkeypatch.setattr(rp, "plan", lambda quick: tiny)
    rows = rp.reproduce(str(tmp_path), quick=True, workers=2)
    for name in ("results.csv", "results.md", "fig2.png", "fig3_4.png", "fig5_6.png", "fig7.png",
                 "map_km1_km2.png", "optimum_vs_speed.png", "sweep.csv", "cases.jsonl"):
        assert (tmp_path / name).stat().st_size > 0, name
    with open(tmp_path / "results.csv") as f:
        table = list(csv.DictReader(f))
    assert len(table) == len(rows)
    iso = next(r for r in rows if r["quantity"].startswith("motor 1 z acc RMS, rotor 392 rad/s,")
               and "without" in r["study"])
    # the isolated motor at 392 rad/s is the paper's closest case: a forced oscillator
    assert iso["paper"] == 17.185 and iso["n_seeds"] == 2
    assert iso["difference_%"] == pytest.approx(100 * (iso["ours_mean"] - 17.185) / 17.185)
    ranking = next(r for r in rows if r["quantity"].startswith("sensitivity ranking"))
    assert "paper Km1 > Km2 > Cm1 > Cm2" in ranking["note"]

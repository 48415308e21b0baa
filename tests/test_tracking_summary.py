"""The end-of-sweep summary reads the records and reports the compute the cache saved."""

from regen_bench.tracking import write_json, write_status
from regen_bench.tracking.summary import summarise_sweep


def test_summary_lists_every_cell_and_the_saved_compute(tmp_path):
    for cell, reused in (("cl-seg", False), ("cl-segw", True)):
        d = tmp_path / cell
        write_json(d / "record.json", {"stages": [{"stage": "prep", "reused": False, "seconds": 0.0},
                                                  {"stage": "classifier", "reused": reused, "seconds": 10.0}]})
        write_status(d, status="done", reason="", cell=cell, sweep="s", seconds=12.0)
    write_status(tmp_path / "mtl_rwae-seg", status="failed", reason="ValueError: boom", cell="mtl_rwae-seg",
                 sweep="s", seconds=1.0)
    text = summarise_sweep(tmp_path)
    for cell in ("cl-seg", "cl-segw", "mtl_rwae-seg", "ValueError: boom"):
        assert cell in text
    assert "10.0 s computed, 10.0 s reused (50 % saved)" in text

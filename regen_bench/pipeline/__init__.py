"""The ReGen pipeline: gating unit, BIP library and streaming inference."""

from regen_bench.pipeline.gating import GATE_KEEP, GATE_NONE, GATE_TOP, GateConfig, GateDecision, decide_gate
from regen_bench.pipeline.library import BipConfig, PrimitiveLibrary, build_library, collect_demos
from regen_bench.pipeline.regen import (Conditioner, MtlPerception, Perception, RawPerception,
                                        ReGenPipeline, SeparatePerception, StepOutput, load_pipeline)

__all__ = ["GATE_KEEP", "GATE_NONE", "GATE_TOP", "GateConfig", "GateDecision", "decide_gate",
           "BipConfig", "PrimitiveLibrary", "build_library", "collect_demos", "Conditioner",
           "MtlPerception", "Perception", "RawPerception", "ReGenPipeline", "SeparatePerception",
           "StepOutput", "load_pipeline"]

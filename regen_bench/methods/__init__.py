"""Method axes: recognisers and generators as one class and one YAML each (docs/methods/adding.md "Adding a method").

:mod:`~regen_bench.methods.protocols` (the interfaces), :mod:`~regen_bench.methods.registry`
(generators by name or ``generator.factory``), :mod:`~regen_bench.methods.pipeline` (a pair as a
streaming pipeline), ``recognizers/`` and ``generators/`` (the built-in ones). Importing this
package loads no torch.
"""

from regen_bench.methods.protocols import Generator, GeneratorStep, Recognizer, run_steps

__all__ = ["Generator", "GeneratorStep", "Recognizer", "run_steps"]

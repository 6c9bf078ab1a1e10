"""The exploration benchmark (``clipxplore bench``): every mode against the paper's baselines,
judged exactly by the generator's ground truth, plus the model analysis and speed.

- :mod:`core.bench.run`: cases, methods, judging and summaries (``run_bench``, ``BenchConfig``);
- :mod:`core.bench.baselines`: the shape-space SVM baseline of attribute mode;
- :mod:`core.bench.measures`: CLIP similarity and the Fréchet distance of sketch embeddings;
- :mod:`core.bench.speed`: the speed section and the machine it ran on;
- :mod:`core.bench.report`: bench.json, report.md and the PNG figures.
"""

from core.bench.report import write_report
from core.bench.run import BenchConfig, run_bench

__all__ = ["BenchConfig", "run_bench", "write_report"]

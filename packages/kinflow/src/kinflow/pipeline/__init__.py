"""kinflow's whole-pipeline commands: ``kinflow demo`` and ``kinflow benchmark``.

They drive every package: kinflow-datagen makes data, kinflow-core trains and samples, kinflow-eval
judges, kinflow-models supplies the shipped model.
"""

__version__ = "0.1.0"

from ._benchmark import markdown as benchmark_markdown
from ._benchmark import run_benchmark
from ._demo import DemoConfig, run_demo

__all__ = ["DemoConfig", "benchmark_markdown", "run_benchmark", "run_demo"]

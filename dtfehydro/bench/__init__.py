"""Benchmarks (``dtfehydro bench ...``): per-stage wall times, measured for the compared methods in one run."""
from .density import bench_density
from .kinetic import bench_kinetic
from .noise import bench_noise
from .scaling import bench_scaling
from .step import bench_step, peak_memory

__all__ = ["bench_density", "bench_kinetic", "bench_noise", "bench_scaling", "bench_step", "peak_memory"]

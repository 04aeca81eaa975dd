"""Benchmarks: the detector's stages, replay throughput and the recorder; figures printed."""

__all__: list[str] = []

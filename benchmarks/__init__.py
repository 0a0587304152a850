"""murkit benchmarks (issue 7): ``python -m benchmarks [--quick]`` prints one table of metrics.

Benchmarks are separate from the tests (style.md): they measure, against a baseline measured in the same run,
and keep their latest table in ``benchmarks/RESULTS.md``. See :mod:`benchmarks.__main__`.
"""

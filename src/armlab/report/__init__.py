"""The reproduction report of ``armlab reproduce``.

>>> from armlab.report.reproduce import reproduce   # doctest: +SKIP
>>> reproduce(Path("out"))                          # doctest: +SKIP
PosixPath('out/report.md')

The submodule :mod:`armlab.report.reproduce` holds the runs, the figures, the bounds
(:data:`~armlab.report.reproduce.BOUNDS`) and the report writer.
"""

"""The readers of measured records, one module per kind of file (:mod:`gearviz.measured` is the entry point).

:mod:`~gearviz.readers.table` (CSV), :mod:`~gearviz.readers.wav`, :mod:`~gearviz.readers.arrays` (NPZ, MAT,
with :mod:`~gearviz.readers.matfile` for the MAT headers); the limits they share are in
:mod:`~gearviz.readers.common`. Each returns a :class:`~gearviz.readers.common.Columns`.
"""

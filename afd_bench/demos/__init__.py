"""Demonstrations: one row per sample (teacher state -> action), with its metadata.

``table`` holds the ``Demonstrations`` class (filters, binding to a domain, writing),
``files`` reads CSV and Parquet files with every cell validated, ``recording`` lets a
domain's teachers play.
"""

from afd_bench.demos.files import read_demos, recorded_domain
from afd_bench.demos.recording import record_demos
from afd_bench.demos.table import (
    KEEP,
    META_PREFIX,
    OPTIONAL,
    PARQUET_KEY,
    REQUIRED,
    Demonstrations,
    default_keep,
    domain_name,
)

__all__ = [
    "KEEP",
    "META_PREFIX",
    "OPTIONAL",
    "PARQUET_KEY",
    "REQUIRED",
    "Demonstrations",
    "default_keep",
    "domain_name",
    "read_demos",
    "recorded_domain",
    "record_demos",
]

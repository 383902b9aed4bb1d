"""Domains: Gymnasium environments with a factored, discrete state."""

from afd_bench.domains.base import Domain, Teacher, TeacherAgent

__all__ = ["Domain", "Teacher", "TeacherAgent"]

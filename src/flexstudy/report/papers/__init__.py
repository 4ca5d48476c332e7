"""Paper-specific forensics, kept apart from the method.

* :mod:`flexstudy.report.papers.discrepancies`: where the T-R paper and flexstudy disagree, and why
  (discussed in ``docs/tr_discrepancies.md``).

The papers' printed values themselves are data in :mod:`flexstudy.papers.reference`.
"""

__all__ = ["discrepancies"]

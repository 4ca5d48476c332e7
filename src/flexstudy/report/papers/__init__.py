"""Paper-specific material, kept apart from the method.

* :mod:`flexstudy.report.papers.reference`: the values printed in the two papers, used only
  as ``paper_*`` reference columns beside computed ones.
* :mod:`flexstudy.report.papers.discrepancies`: forensics of where the T-R paper and
  flexstudy disagree, and why (discussed in ``docs/tr_discrepancies.md``).

The core library (:mod:`flexstudy`) never imports this subpackage.
"""

__all__ = ["reference", "discrepancies"]

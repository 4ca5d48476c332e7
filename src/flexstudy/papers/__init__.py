"""The values printed in the two papers (:mod:`flexstudy.papers.reference`): data, not method.

They are used as ``paper_*`` reference columns beside computed ones, and as the papers' gain sets
where a study evaluates a paper's own design; no computation is tuned to them. The data sit beside
the wings (every wing may read them); the paper-specific forensics stay in
:mod:`flexstudy.report.papers`.
"""

__all__ = ["reference"]

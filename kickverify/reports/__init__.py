"""Reports: figures, tables and the HTML/Markdown/JSON writers, and the CI gate.

``run_report`` runs the whole chain for one robot and spec and writes ``report.html``
(self-contained), ``report.md``, ``results.json`` and ``figures/*.png``.
"""

from kickverify.reports.report import SCHEMA_FILE, SCHEMA_VERSION, run_report

__all__ = ["SCHEMA_FILE", "SCHEMA_VERSION", "run_report"]

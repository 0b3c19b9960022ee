"""Reports: figures, tables and the HTML/Markdown/JSON writers.

``run_report`` runs every stage that is built for one robot and spec and writes ``report.md``,
``report.html`` (self-contained) and ``results.json`` into the output directory. Stages that are
not built yet are named in the report; no section is filled with placeholder numbers.
"""

from kickverify.reports.report import SCHEMA_VERSION, run_report

__all__ = ["SCHEMA_VERSION", "run_report"]

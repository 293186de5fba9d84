"""Verification and validation catalogue: ``pipefsi verify`` (issue 5).

* :mod:`pipefsi.verify.references` -- independent reference values (closed
  forms of docs/theory.md#closed-form-limits and published benchmarks, exact transfer matrices); no
  code shared with the solver.  The test oracles re-export it.
* :mod:`pipefsi.verify.cases` -- the catalogue: :class:`~pipefsi.verify.cases.Row`
  (one compared quantity), :class:`~pipefsi.verify.cases.Case` and
  :data:`~pipefsi.verify.cases.CASES`; the model file of every case is in
  ``pipefsi/verify/models/`` with its source in a comment at the top.
* :mod:`pipefsi.verify.report` -- the generated report (docs/validation.md).
* :mod:`pipefsi.verify.cli` -- the command line.

Interface of the optional module ``pipefsi.verify.seed_studies`` (the seed's
parametric studies), used by the report when it is importable:

* ``rows() -> list[Row]`` -- its compared quantities, in the Row format of
  :mod:`pipefsi.verify.cases`;
* ``report_section(img_dir: pathlib.Path) -> str`` -- markdown (headings
  from level ``##`` down); it writes its figures into ``img_dir``, which is
  always ``REPORT_DIR/img/validation``, so a figure ``x.png`` is linked from
  the markdown as ``img/validation/x.png``.
"""

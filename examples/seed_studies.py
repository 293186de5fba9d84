"""The seed's parametric studies on System 1 (Zhao, Zhang & Ji 2016, sec. 5).

Runs the seed's studies — hose length, moduli and density, pipe bore, wall
thickness, Young's modulus and density — on the assumed System 1 model,
draws the FRF overlays like the seed's Figs 8-14 and prints the markdown
section (Tables 4 and 5 next to the seed's, the point-by-point comparison)
and the verification rows::

    python examples/seed_studies.py [IMG_DIR [REPORT.md]]

IMG_DIR defaults to ``docs/img/seed_studies``; with REPORT.md the section is
also written there (image links relative to it).  About a minute on the
2-core development machine (15 modal solves, 32 FRFs).
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

from pipefsi.verify import seed_studies

ROOT = Path(__file__).resolve().parents[1]


def main(argv: list[str]) -> int:
    img_dir = Path(argv[0]) if argv else ROOT / "docs" / "img" / "seed_studies"
    report = Path(argv[1]) if len(argv) > 1 else None
    t0 = time.perf_counter()
    md = seed_studies.report_section(img_dir, link_dir=report.parent if report else None)
    rows = seed_studies.rows()
    dt = time.perf_counter() - t0
    print(md)
    print("### Rows for `pipefsi verify`\n")
    print("| case | quantity | reference | computed | tolerance | verdict |")
    print("|---|---|---:|---:|---:|---|")
    for r in rows:
        print(f"| {r.case} | {r.quantity} | {r.reference:.4g} | {r.computed:.4g} | "
              f"{r.tolerance:.3g} | {r.verdict} |")
    if report is not None:
        report.write_text(md, encoding="utf-8")
        print(f"\nwrote {report}")
    print(f"\nfigures in {img_dir}; total {dt:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))

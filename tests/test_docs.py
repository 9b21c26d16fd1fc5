"""The documentation stays true: the generated format page is current, and every file the
repository cites exists in it."""

import re
import subprocess
import sys

from tests.conftest import ROOT


def test_the_world_format_page_is_current():
    r = subprocess.run([sys.executable, str(ROOT / "tools" / "gen_docs.py"), "--check"])
    assert r.returncode == 0, "docs/world-format.md is stale: python tools/gen_docs.py"


def test_every_cited_file_exists():
    cited = re.compile(r"\b((?:docs|tools|worlds|maps|examples)/[\w./-]+\.(?:md|py|json|png|sh))")
    missing = []
    for path in [*ROOT.glob("*.md"), *ROOT.glob("docs/*.md"), *ROOT.rglob("apfcc2d/**/*.py"),
                 *ROOT.glob("tools/*.py")]:
        for ref in cited.findall(path.read_text()):
            if not (ROOT / ref.rstrip(".")).exists():
                missing.append(f"{path.relative_to(ROOT)} cites {ref}")
    assert not missing, missing
    assert not [p for p in ROOT.rglob("apfcc2d/**/*.py") if "PAPER.md" in p.read_text()]

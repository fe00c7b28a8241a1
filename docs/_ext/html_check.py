"""A check of the built pages that ``-W`` does not make: every tag is an HTML element written
as Sphinx writes it (lower case), and every element that must be closed is.

Markdown that goes wrong quietly becomes raw HTML: a code span broken by a line that starts
with ``>`` leaves ``Config<S>`` as a ``<S>`` tag, which a browser reads as strike-through to
the end of the page. Sphinx sees no error in that; this check does.
"""

from __future__ import annotations

from html.parser import HTMLParser
from pathlib import Path

__all__ = ["HTML_ELEMENTS", "page_problems", "site_problems"]

#: The elements a page may hold (HTML5, and the SVG and MathML ones Sphinx and furo emit).
HTML_ELEMENTS = frozenset("""
a abbr address article aside audio b base bdi bdo blockquote body br button canvas caption
cite code col colgroup data datalist dd del details dfn dialog div dl dt em embed fieldset
figcaption figure footer form h1 h2 h3 h4 h5 h6 head header hgroup hr html i iframe img input
ins kbd label legend li link main map mark menu meta meter nav noscript object ol optgroup
option output p param picture pre progress q rp rt ruby s samp script search section select
slot small source span strong style sub summary sup table tbody td template textarea tfoot th
thead time title tr track u ul var video wbr
svg symbol use path g defs circle rect line polyline polygon ellipse title desc lineargradient
stop clippath mask text tspan
math mi mo mn ms mtext mrow msup msub msubsup mfrac msqrt mroot mtable mtr mtd mspace
""".split())
#: Elements with no end tag.
VOID = frozenset("area base br col embed hr img input link meta param source track wbr".split())
#: Elements whose end tag HTML lets a page leave out.
OPTIONAL_END = frozenset("p li dt dd tr td th thead tbody tfoot option optgroup colgroup rp "
                         "rt".split())


class _Checker(HTMLParser):
    def __init__(self) -> None:
        super().__init__(convert_charrefs=True)
        self.problems: list[str] = []
        self.open: list[tuple[str, int]] = []

    def _where(self) -> str:
        return f"line {self.getpos()[0]}"

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        raw = self.get_starttag_text() or ""
        written = raw[1:1 + len(tag)]
        if tag not in HTML_ELEMENTS or (written != tag and written.lower() == tag
                                        and not self.open_in_svg()):
            self.problems.append(f"{self._where()}: {raw[:40]!r} is not an HTML tag as a page "
                                 f"writes it (raw text from the source?)")
        if tag not in VOID and not raw.endswith("/>"):
            self.open.append((tag, self.getpos()[0]))

    def open_in_svg(self) -> bool:
        return any(t in ("svg", "math") for t, _ in self.open)

    def handle_startendtag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        if tag not in HTML_ELEMENTS:
            self.problems.append(f"{self._where()}: <{tag}/> is not an HTML tag")

    def handle_endtag(self, tag: str) -> None:
        if tag in VOID:
            return
        names = [t for t, _ in self.open]
        if tag not in names:
            self.problems.append(f"{self._where()}: </{tag}> closes nothing")
            return
        while self.open:
            name, line = self.open.pop()
            if name == tag:
                return
            if name not in OPTIONAL_END:
                self.problems.append(f"line {line}: <{name}> is not closed (</{tag}> at "
                                     f"{self._where()})")

    def close(self) -> None:
        super().close()
        self.problems += [f"line {line}: <{name}> is not closed" for name, line in self.open
                          if name not in OPTIONAL_END]


def page_problems(html: str) -> list[str]:
    """The problems of one page's HTML text (empty when it is well formed)."""
    checker = _Checker()
    checker.feed(html)
    checker.close()
    return checker.problems


def site_problems(site: str | Path) -> list[str]:
    """Every problem of every ``*.html`` under ``site``, each prefixed with its page."""
    root = Path(site)
    return [f"{page.relative_to(root)}: {problem}" for page in sorted(root.rglob("*.html"))
            for problem in page_problems(page.read_text(errors="replace"))]

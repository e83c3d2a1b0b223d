r"""Formulas rendered at build time: an offline Sphinx math renderer on matplotlib's mathtext.

The site must read offline, so it loads no MathJax from a CDN: each formula (``$...$``,
``$$...$$``, ``:math:``) becomes an SVG image under ``_images/math/``, its glyphs drawn as paths (no
font needed), its LaTeX source as the image's ``alt`` text. matplotlib is a runtime dependency of
ctkit, so the documentation needs nothing more. mathtext reads a subset of TeX (fractions, roots,
accents, Greek, sub- and superscripts, ``\,``; no environments such as ``aligned``): a formula it
cannot parse is a build warning naming the page and the formula, and ``-W`` fails the build.

:func:`render_svg` is the one place that turns TeX into SVG; ``tests/test_docs.py`` renders every
formula of the pages through it.
"""

from __future__ import annotations

import hashlib
import io
import re
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from docutils import nodes
    from sphinx.application import Sphinx
    from sphinx.writers.html5 import HTML5Translator

#: Font sizes [pt] of inline and display formulas (1 pt = 4/3 CSS px; furo's body text is 12-13 pt).
INLINE_SIZE = 13.0
DISPLAY_SIZE = 15.0
CSS_NAME = "mathsvg.css"
# Black glyphs on furo's dark background would vanish: invert them there.
CSS = """\
img.math { display: inline; margin: 0; }
div.math.mathsvg { text-align: center; margin: 1em 0; overflow-x: auto; }
div.math.mathsvg img.math { display: inline-block; }
body[data-theme="dark"] img.math { filter: invert(1); }
@media (prefers-color-scheme: dark) {
  body:not([data-theme="light"]) img.math { filter: invert(1); }
}
"""


def render_svg(tex: str, size: float = INLINE_SIZE) -> tuple[bytes, float]:
    """Render the TeX formula ``tex`` (without dollars) to SVG with matplotlib's mathtext.

    Args:
        tex: the formula, as written between the dollars; line breaks are spaces.
        size: the font size [pt].

    Returns:
        The SVG document, and the formula's depth below the baseline [pt] (for inline alignment).

    Raises:
        ValueError: mathtext cannot parse ``tex`` (its message says where).
    """
    import matplotlib as mpl
    from matplotlib import mathtext
    from matplotlib.font_manager import FontProperties

    formula = " ".join(tex.split())
    if not formula:
        raise ValueError("an empty formula")
    out = io.BytesIO()
    style = {
        "mathtext.fontset": "cm",  # Computer Modern, as TeX sets it
        "svg.fonttype": "path",  # glyphs as paths: no font needed to show them
        "svg.hashsalt": "ctkit",  # the same ids for the same formula, build after build
        "savefig.transparent": True,  # the page's background shows through (dark theme too)
    }
    with mpl.rc_context(style):
        depth = mathtext.math_to_image(
            f"${formula}$", out, prop=FontProperties(size=size), dpi=72, format="svg"
        )
    # no creation date or tool comment: the same formula gives the same bytes
    svg = re.sub(rb"<metadata>.*?</metadata>", b"", out.getvalue(), flags=re.DOTALL)
    return svg, float(depth)


def _image(translator: HTML5Translator, tex: str, size: float) -> tuple[str, float] | None:
    """Write the SVG of ``tex`` once under ``_images/math/``; its URL from the page, its depth."""
    from sphinx.util import logging

    try:
        svg, depth = render_svg(tex, size)
    except ValueError as exc:
        logging.getLogger(__name__).warning(
            "mathtext cannot render the formula %r: %s (rewrite it in the TeX subset of "
            "matplotlib's mathtext, see docs/mathsvg.py)",
            tex,
            str(exc).strip().splitlines()[-1] if str(exc).strip() else exc,
            location=translator.builder.current_docname,
            type="ctkit",
            subtype="math",
        )
        return None
    name = hashlib.sha1(svg).hexdigest()[:16] + ".svg"
    folder = Path(translator.builder.outdir, translator.builder.imagedir, "math")
    folder.mkdir(parents=True, exist_ok=True)
    if not (folder / name).exists():
        (folder / name).write_bytes(svg)
    return f"{translator.builder.imgpath}/math/{name}", depth


def _visit_inline(translator: HTML5Translator, node: nodes.math) -> None:
    from docutils import nodes

    tex = node.astext()
    image = _image(translator, tex, INLINE_SIZE)
    if image is None:
        translator.body.append(f'<code class="math">{translator.encode(tex)}</code>')
    else:
        src, depth = image
        translator.body.append(
            f'<img class="math" src="{src}" alt="{translator.attval(tex)}" '
            f'style="vertical-align: {-depth:.2f}pt"/>'
        )
    raise nodes.SkipNode


def _visit_block(translator: HTML5Translator, node: nodes.math_block) -> None:
    from docutils import nodes
    from sphinx.locale import _
    from sphinx.util.math import get_node_equation_number

    translator.body.append(translator.starttag(node, "div", CLASS="math mathsvg"))
    if node["number"]:
        number = get_node_equation_number(translator, node)
        translator.body.append(f'<span class="eqno">({number})')
        translator.add_permalink_ref(node, _("Link to this equation"))
        translator.body.append("</span>")
    for part in (p for p in node.astext().split("\n\n") if p.strip()):
        image = _image(translator, part, DISPLAY_SIZE)
        if image is None:
            translator.body.append(f'<pre class="math">{translator.encode(part)}</pre>')
        else:
            translator.body.append(
                f'<p><img class="math" src="{image[0]}" alt="{translator.attval(part)}"/></p>'
            )
    translator.body.append("</div>\n")
    raise nodes.SkipNode


def _write_css(app: Sphinx, exc: Exception | None) -> None:
    if exc is None and app.builder.format == "html":
        static = Path(app.builder.outdir, "_static")
        static.mkdir(parents=True, exist_ok=True)
        (static / CSS_NAME).write_text(CSS)


def setup(app: Sphinx) -> dict[str, object]:
    """Register the ``mathsvg`` renderer; select it with ``html_math_renderer = "mathsvg"``."""
    app.add_html_math_renderer("mathsvg", (_visit_inline, None), (_visit_block, None))
    app.add_css_file(CSS_NAME)
    app.connect("build-finished", _write_css)
    return {"parallel_read_safe": True, "parallel_write_safe": True}

"""PDF writer for the report blocks (reportlab platypus, A4)."""
from __future__ import annotations

import html
import io
import re
from xml.sax.saxutils import escape as xml_escape
from pathlib import Path
from typing import Any

from reportlab.lib import colors
from reportlab.lib.enums import TA_CENTER, TA_RIGHT
from reportlab.lib.pagesizes import A4
from reportlab.lib.styles import ParagraphStyle
from reportlab.lib.units import mm
from reportlab.pdfbase import pdfmetrics
from reportlab.platypus import (BaseDocTemplate, CondPageBreak, Frame, Image,
                                NextPageTemplate, PageTemplate, Paragraph, Spacer)
from reportlab.platypus import PageBreak as RLPageBreak
from reportlab.platypus import Table as RLTable
from reportlab.platypus import TableStyle
from reportlab.platypus.flowables import PageBreakIfNotEmpty
from reportlab.platypus.tableofcontents import TableOfContents

from ._doc import (Block, Bullets, Code, Figure, Heading, PageBreak, Para, Table,
                   TitlePage)
from ._files import part_file

PAGE_W, PAGE_H = A4
MARGIN_L = MARGIN_R = 20 * mm
MARGIN_T = 18 * mm
MARGIN_B = 20 * mm
FRAME_W = PAGE_W - MARGIN_L - MARGIN_R
FRAME_H = PAGE_H - MARGIN_T - MARGIN_B

INK = colors.HexColor("#1F2933")
MUTED = colors.HexColor("#52606D")
ACCENT = colors.HexColor("#1F4E79")
RULE = colors.HexColor("#9AA5B1")
HEAD_BG = colors.HexColor("#E1E7EE")
ZEBRA = colors.HexColor("#F5F7FA")
CODE_BG = colors.HexColor("#F1F3F5")
STATUS = {  # text colour, background
    "PASS": (colors.HexColor("#1B6E35"), colors.HexColor("#E2F3E7")),
    "MISS": (colors.HexColor("#A3231B"), colors.HexColor("#FBE3E0")),
    "n/a": (colors.HexColor("#52606D"), colors.HexColor("#ECEFF2")),
    "STALE": (colors.HexColor("#8A4B00"), colors.HexColor("#FFEFD2")),
}

# ---------------------------------------------------------------------- fonts

_FONTS: dict[str, str] | None = None


def _fonts() -> dict[str, str]:
    """Register DejaVu (shipped with matplotlib) for full Unicode (≤, ρ, √ ...);
    fall back to the standard Type 1 fonts."""
    global _FONTS
    if _FONTS is not None:
        return _FONTS
    fonts = {"regular": "Helvetica", "bold": "Helvetica-Bold", "italic": "Helvetica-Oblique",
             "bolditalic": "Helvetica-BoldOblique", "mono": "Courier", "unicode": ""}
    try:
        import matplotlib
        from reportlab.lib.fonts import addMapping
        from reportlab.pdfbase.ttfonts import TTFont

        d = Path(matplotlib.get_data_path()) / "fonts" / "ttf"
        files = {"WcDejaVu": "DejaVuSans.ttf", "WcDejaVu-Bold": "DejaVuSans-Bold.ttf",
                 "WcDejaVu-Oblique": "DejaVuSans-Oblique.ttf",
                 "WcDejaVu-BoldOblique": "DejaVuSans-BoldOblique.ttf",
                 "WcDejaVuMono": "DejaVuSansMono.ttf"}
        if all((d / f).is_file() for f in files.values()):
            registered = set(pdfmetrics.getRegisteredFontNames())
            for name, f in files.items():
                if name not in registered:
                    pdfmetrics.registerFont(TTFont(name, str(d / f)))
            addMapping("WcDejaVu", 0, 0, "WcDejaVu")
            addMapping("WcDejaVu", 1, 0, "WcDejaVu-Bold")
            addMapping("WcDejaVu", 0, 1, "WcDejaVu-Oblique")
            addMapping("WcDejaVu", 1, 1, "WcDejaVu-BoldOblique")
            addMapping("WcDejaVuMono", 0, 0, "WcDejaVuMono")
            addMapping("WcDejaVuMono", 1, 0, "WcDejaVuMono")
            addMapping("WcDejaVuMono", 0, 1, "WcDejaVuMono")
            addMapping("WcDejaVuMono", 1, 1, "WcDejaVuMono")
            fonts = {"regular": "WcDejaVu", "bold": "WcDejaVu-Bold",
                     "italic": "WcDejaVu-Oblique", "bolditalic": "WcDejaVu-BoldOblique",
                     "mono": "WcDejaVuMono", "unicode": "yes"}
    except Exception:  # pragma: no cover - any font problem: standard fonts
        pass
    _FONTS = fonts
    return fonts


_ASCII = {"≤": "<=", "≥": ">=", "≠": "!=", "–": "-", "—": "-", "…": "...", "·": "-",
          "×": "x", "√": "sqrt", "ρ": "rho", "Δ": "d", "∞": "inf", "±": "+/-", "²": "^2",
          "³": "^3", "°": " deg", "→": "->", "≈": "~"}


def _plain_font_text(s: str) -> str:
    if _fonts()["unicode"]:
        return s
    s = "".join(_ASCII.get(ch, ch) for ch in s)
    return s.encode("latin-1", "replace").decode("latin-1")


# ---------------------------------------------------------------------- inline md

_CODE_RE = re.compile(r"`([^`]+)`")
_LINK_RE = re.compile(r"\[([^\]]+)\]\(([^)\s]+)\)")
_BOLD_RE = re.compile(r"\*\*(?=\S)(.+?)(?<=\S)\*\*")
_ITAL_RE = re.compile(r"(?<![\w*])\*(?=\S)(.+?)(?<=\S)\*(?![\w*])")
_UITAL_RE = re.compile(r"(?<![\w])_(?=\S)(.+?)(?<=\S)_(?![\w])")


def inline(text: str, mono_size: float | None = None) -> str:
    """Simple inline Markdown to reportlab paragraph markup."""
    f = _fonts()
    text = _plain_font_text(str(text))
    codes: list[str] = []

    def keep_code(m: re.Match) -> str:
        size = f' size="{mono_size:.1f}"' if mono_size else ""
        codes.append(f'<font face="{f["mono"]}"{size}>{html.escape(m.group(1), quote=False)}'
                     "</font>")
        return f"\x00{len(codes) - 1}\x00"

    text = _CODE_RE.sub(keep_code, text)
    links: list[str] = []

    def keep_link(m: re.Match) -> str:
        links.append(f'<link href="{html.escape(m.group(2))}" color="#1F4E79">'
                     f"{html.escape(m.group(1), quote=False)}</link>")
        return f"\x01{len(links) - 1}\x01"

    text = _LINK_RE.sub(keep_link, text)
    text = html.escape(text, quote=False)
    text = _BOLD_RE.sub(r"<b>\1</b>", text)
    text = _ITAL_RE.sub(r"<i>\1</i>", text)
    text = _UITAL_RE.sub(r"<i>\1</i>", text)
    text = re.sub("\x01(\\d+)\x01", lambda m: links[int(m.group(1))], text)
    text = re.sub("\x00(\\d+)\x00", lambda m: codes[int(m.group(1))], text)
    return text


def plain(text: str) -> str:
    """Text without Markdown markers, for measuring widths."""
    t = _CODE_RE.sub(r"\1", str(text))
    t = _LINK_RE.sub(r"\1", t)
    t = t.replace("**", "")
    return _plain_font_text(t)


# ---------------------------------------------------------------------- styles


def _styles() -> dict[str, ParagraphStyle]:
    f = _fonts()
    base = ParagraphStyle("body", fontName=f["regular"], fontSize=9.5, leading=13.2,
                          textColor=INK, spaceAfter=5)
    s = {
        "body": base,
        "meta": ParagraphStyle("meta", parent=base, fontSize=8.8, leading=12, textColor=MUTED,
                               spaceAfter=6),
        "note": ParagraphStyle("note", parent=base, fontName=f["italic"], fontSize=8.3,
                               leading=11, textColor=MUTED, spaceAfter=6),
        "warning": ParagraphStyle("warning", parent=base, backColor=STATUS["STALE"][1],
                                  borderColor=colors.HexColor("#E0A040"), borderWidth=0.6,
                                  borderPadding=5, leftIndent=5, rightIndent=5,
                                  spaceBefore=6, spaceAfter=12),
        "bullet": ParagraphStyle("bullet", parent=base, leftIndent=12, bulletIndent=3,
                                 spaceAfter=2),
        "bullet_nested": ParagraphStyle("bullet_nested", parent=base, leftIndent=24,
                                        bulletIndent=15, spaceAfter=2),
        "code": ParagraphStyle("code", parent=base, fontName=f["mono"], fontSize=8.5,
                               leading=11, backColor=CODE_BG, borderColor=colors.HexColor("#D5DBE1"),
                               borderWidth=0.5, borderPadding=5, leftIndent=5, rightIndent=5,
                               spaceBefore=3, spaceAfter=10),
        "h1": ParagraphStyle("h1", parent=base, fontName=f["bold"], fontSize=16, leading=20,
                             textColor=ACCENT, spaceBefore=2, spaceAfter=8, keepWithNext=1),
        "h2": ParagraphStyle("h2", parent=base, fontName=f["bold"], fontSize=12, leading=15,
                             textColor=ACCENT, spaceBefore=10, spaceAfter=5, keepWithNext=1),
        "h3": ParagraphStyle("h3", parent=base, fontName=f["bold"], fontSize=10, leading=13,
                             spaceBefore=6, spaceAfter=3, keepWithNext=1),
        "tabletitle": ParagraphStyle("tabletitle", parent=base, fontName=f["bold"],
                                     fontSize=9, leading=12, spaceBefore=6, spaceAfter=3,
                                     keepWithNext=1),
        "caption": ParagraphStyle("caption", parent=base, fontName=f["italic"], fontSize=8.5,
                                  leading=11, alignment=TA_CENTER, textColor=MUTED,
                                  spaceBefore=2, spaceAfter=12),
        "title": ParagraphStyle("title", parent=base, fontName=f["bold"], fontSize=28,
                                leading=34, textColor=ACCENT, spaceAfter=10),
        "subtitle": ParagraphStyle("subtitle", parent=base, fontSize=13, leading=17,
                                   textColor=MUTED, spaceAfter=24),
        "verdict": ParagraphStyle("verdict", parent=base, fontName=f["bold"], fontSize=11,
                                  leading=15, backColor=HEAD_BG, borderPadding=8,
                                  spaceBefore=20, spaceAfter=10),
        "toc1": ParagraphStyle("toc1", parent=base, fontSize=10, leading=14, leftIndent=10,
                               firstLineIndent=-10),
        "toc2": ParagraphStyle("toc2", parent=base, fontSize=8.8, leading=11.5, leftIndent=26,
                               firstLineIndent=-10, textColor=MUTED),
    }
    return s


# ---------------------------------------------------------------------- tables

_PAD = 3.0   # cell padding left/right (pt)


def _measure(text: str, font: str, mono: str, size: float) -> tuple[float, float]:
    """Natural (one line) and longest-word width of a cell's text; ```code```
    spans are measured in the monospace font, as they are drawn."""
    nat = mn = 0.0
    t = _LINK_RE.sub(r"\1", str(text)).replace("**", "")
    for line in t.split("\n"):
        width = 0.0
        word = 0.0
        for k, seg in enumerate(line.split("`")):
            fn, sz = (mono, size * 0.95) if k % 2 else (font, size)
            seg = _plain_font_text(seg)
            width += pdfmetrics.stringWidth(seg, fn, sz)
            parts = re.split(r"(\s+)", seg)
            for w in parts:
                if not w:
                    continue
                if w.isspace():
                    mn = max(mn, word)
                    word = 0.0
                else:
                    word += pdfmetrics.stringWidth(w, fn, sz)
        mn = max(mn, word)
        nat = max(nat, width)
    return nat, mn


def _cell_widths(texts: list[str], font: str, bold: str, size: float,
                 header: bool) -> tuple[float, float]:
    """Natural (one line) and minimal (longest word) width of a column's cells."""
    mono = _fonts()["mono"]
    nat = mn = 0.0
    for t in texts:
        status = plain(t).strip() in STATUS          # drawn bold
        n, m = _measure(t, bold if (header or status) else font, mono, size)
        nat, mn = max(nat, n), max(mn, m)
    return nat + 2 * _PAD + 1, mn + 2 * _PAD + 1


def _fit(t: Table, width: float) -> tuple[float, list[float]] | None:
    """Pick a font size and column widths so the table fits ``width``; None if it
    cannot without splitting the columns.

    Preference order: body cells on one line at 8 pt (headers on one line, then
    wrapped at spaces/underscores), the same at 7.2 pt, then wrapped body cells
    at 7.2 pt and 6.5 pt.
    """
    f = _fonts()
    ncol = len(t.header)
    for size in (8.0, 7.2, 6.5):
        pref, one, mn = [], [], []
        for k in range(ncol):
            body = [r[k] if k < len(r) else "" for r in t.rows]
            bn, bm = _cell_widths(body, f["regular"], f["bold"], size, False)
            hn, _ = _cell_widths([t.header[k]], f["bold"], f["bold"], size, False)
            _, hm = _cell_widths([re.sub(r"([_/-])", r"\1 ", t.header[k])], f["bold"],
                                 f["bold"], size, False)
            # no column may claim more than ~30 % of the width just because it
            # holds long prose: it wraps instead
            pref.append(max(min(max(bn, hn), 0.3 * width), bm, hm, 18.0))
            one.append(max(bn, hm, 18.0))
            mn.append(max(bm, hm, 18.0))
        levels = {8.0: [(one, pref)], 7.2: [(one, pref), (mn, pref)], 6.5: [(mn, pref)]}[size]
        for lo, hi in levels:
            if sum(lo) <= width:
                target = width
                if t.kind == "data" and sum(hi) <= width:
                    # a narrow data table is not stretched over the whole page
                    # (never below the one-line widths: a long cell would get a negative share)
                    target = min(width, max(sum(hi) * 1.3, 0.55 * width, sum(lo)))
                return size, _distribute(lo, hi, target)
    return None


def _distribute(lo: list[float], hi: list[float], width: float) -> list[float]:
    slack = [max(h - l_, 0.0) for l_, h in zip(lo, hi)]
    room = width - sum(lo)
    tot = sum(slack)
    if tot >= room and tot > 0:
        return [l_ + s_ * room / tot for l_, s_ in zip(lo, slack)]
    ws = [l_ + s_ for l_, s_ in zip(lo, slack)]
    extra = width - sum(ws)
    tw = sum(ws)
    return [w + extra * w / tw for w in ws]


def _split_columns(t: Table, width: float) -> list[Table]:
    """Split a table that is too wide into several, repeating the key columns."""
    rep = max(1, min(t.repeat_cols, len(t.header) - 1))
    rest = list(range(rep, len(t.header)))
    parts: list[list[int]] = []
    cur: list[int] = []
    for k in rest:
        trial = list(range(rep)) + cur + [k]
        if cur and _fit(_subtable(t, trial), width) is None:
            parts.append(cur)
            cur = [k]
        else:
            cur.append(k)
    if cur:
        parts.append(cur)
    out = []
    for i, cols in enumerate(parts):
        sub = _subtable(t, list(range(rep)) + cols)
        if len(parts) > 1:
            sub.title = (t.title + " " if t.title else "") + f"(part {i + 1} of {len(parts)})"
            sub.note = t.note if i == len(parts) - 1 else ""
        out.append(sub)
    return out


def _subtable(t: Table, cols: list[int]) -> Table:
    return Table([t.header[k] for k in cols],
                 [[r[k] if k < len(r) else "" for k in cols] for r in t.rows],
                 title=t.title, note=t.note, groups=t.groups,
                 numeric=[t.numeric[k] if k < len(t.numeric) else False for k in cols],
                 repeat_cols=t.repeat_cols, kind=t.kind)


class _NoSplitTable(RLTable):
    """A short table: moved to the next page whole rather than split."""

    def split(self, availWidth, availHeight):  # noqa: N803 (reportlab API)
        if availHeight < FRAME_H - 1:     # not at the top of a page: move it whole
            return []
        return super().split(availWidth, availHeight)


def _wrap_header(text: str, font: str, size: float, width: float) -> str:
    """Header markup with line breaks after underscores or spaces, so that metric
    keys like ``front_error_mm`` wrap at their natural joints."""
    txt = plain(text)
    pieces = re.findall(r"[^_/\-\s]*[_/\-]+|[^_/\-\s]+\s*|\s+", txt)
    lines: list[str] = []
    cur = ""
    for piece in pieces:
        trial = cur + piece
        if cur and pdfmetrics.stringWidth(trial.rstrip(), font, size) > width:
            lines.append(cur.rstrip())
            cur = piece.lstrip()
        else:
            cur = trial
    if cur.strip():
        lines.append(cur.rstrip())
    return "<br/>".join(html.escape(ln, quote=False) for ln in lines)


def _status_of(cell: str) -> str | None:
    p = plain(cell).strip()
    return p if p in STATUS else None


def _rl_table(t: Table, st: dict[str, ParagraphStyle]) -> list[Any]:
    fit = _fit(t, FRAME_W)
    if fit is None:
        parts: list[Any] = []
        for sub in _split_columns(t, FRAME_W):
            parts += _rl_table(sub, st)
        return parts
    size, widths = fit
    f = _fonts()
    lead = size * 1.25
    cell = ParagraphStyle("cell", fontName=f["regular"], fontSize=size, leading=lead,
                          textColor=INK, splitLongWords=1)
    cell_r = ParagraphStyle("cellr", parent=cell, alignment=TA_RIGHT)
    head = ParagraphStyle("head", parent=cell, fontName=f["bold"], textColor=INK)
    head_r = ParagraphStyle("headr", parent=head, alignment=TA_RIGHT)
    key = ParagraphStyle("key", parent=cell, fontName=f["bold"])
    ncol = len(t.header)
    num = [k < len(t.numeric) and t.numeric[k] for k in range(ncol)]
    data = [[Paragraph(_wrap_header(h, f["bold"], size, widths[k] - 2 * _PAD - 1),
                       head_r if num[k] else head) for k, h in enumerate(t.header)]]
    cmds: list[tuple] = [
        ("VALIGN", (0, 0), (-1, -1), "TOP"),
        ("LEFTPADDING", (0, 0), (-1, -1), _PAD),
        ("RIGHTPADDING", (0, 0), (-1, -1), _PAD),
        ("TOPPADDING", (0, 0), (-1, -1), 2),
        ("BOTTOMPADDING", (0, 0), (-1, -1), 2.5),
        ("BACKGROUND", (0, 0), (-1, 0), HEAD_BG),
        ("LINEABOVE", (0, 0), (-1, 0), 0.9, ACCENT),
        ("LINEBELOW", (0, 0), (-1, 0), 0.6, ACCENT),
        ("LINEBELOW", (0, -1), (-1, -1), 0.9, ACCENT),
    ]
    for i, row in enumerate(t.rows, 1):
        cells = []
        for k in range(ncol):
            txt = row[k] if k < len(row) else ""
            s = _status_of(txt)
            if s:
                fg, bg = STATUS[s]
                sty = ParagraphStyle(f"st{s}", parent=cell, fontName=f["bold"], textColor=fg,
                                     alignment=TA_CENTER)
                cells.append(Paragraph(html.escape(plain(txt)), sty))
                cmds.append(("BACKGROUND", (k, i), (k, i), bg))
            else:
                sty = cell_r if num[k] else (key if (t.kind == "kv" and k == 0) else cell)
                cells.append(Paragraph(inline(txt, size * 0.95), sty))
        data.append(cells)
    # zebra shading by row group (a summary group is all target rows of a rung)
    groups = t.groups or [(r, r) for r in range(len(t.rows))]
    for gi, (a, b) in enumerate(groups):
        if gi % 2 == 1:
            cmds.insert(0, ("BACKGROUND", (0, a + 1), (-1, b + 1), ZEBRA))
        if gi > 0:
            cmds.append(("LINEABOVE", (0, a + 1), (-1, a + 1), 0.35, RULE))
    for col, a, b in t.spans:
        if col < ncol:
            cmds.append(("SPAN", (col, a + 1), (col, b + 1)))
    cls = _NoSplitTable if len(t.rows) <= 12 else RLTable
    # a key-value table's value cell may be taller than a page (a long note): let it split
    tbl = cls(data, colWidths=widths, repeatRows=1, hAlign="LEFT", splitInRow=int(t.kind == "kv"))
    tbl.setStyle(TableStyle(cmds))
    flow: list[Any] = []
    if t.title:
        flow.append(Paragraph(inline(t.title), st["tabletitle"]))
    flow.append(tbl)
    if t.note:
        flow.append(Spacer(1, 3))
        flow.append(Paragraph(inline(t.note), st["note"]))
    return flow + [Spacer(1, 8)]


# ---------------------------------------------------------------------- document


class _Doc(BaseDocTemplate):
    def __init__(self, filename: str | io.BytesIO, footer: str, **kw: Any) -> None:
        super().__init__(filename, pagesize=A4, leftMargin=MARGIN_L, rightMargin=MARGIN_R,
                         topMargin=MARGIN_T, bottomMargin=MARGIN_B, **kw)
        self.footer = footer
        frame = Frame(MARGIN_L, MARGIN_B, FRAME_W, FRAME_H, id="body", leftPadding=0,
                      rightPadding=0, topPadding=0, bottomPadding=0)
        self.addPageTemplates([
            PageTemplate("title", frames=[frame], onPage=self._title_page),
            PageTemplate("body", frames=[frame], onPage=self._body_page),
        ])

    def _title_page(self, canv, doc) -> None:
        canv.saveState()
        canv.setFillColor(ACCENT)
        canv.rect(0, PAGE_H - 14 * mm, PAGE_W, 14 * mm, stroke=0, fill=1)
        canv.restoreState()

    def _body_page(self, canv, doc) -> None:
        f = _fonts()
        canv.saveState()
        canv.setStrokeColor(RULE)
        canv.setLineWidth(0.5)
        y = MARGIN_B - 8 * mm
        canv.line(MARGIN_L, y + 4 * mm, PAGE_W - MARGIN_R, y + 4 * mm)
        canv.setFont(f["regular"], 7.5)
        canv.setFillColor(MUTED)
        canv.drawString(MARGIN_L, y, _plain_font_text(self.footer))
        canv.drawRightString(PAGE_W - MARGIN_R, y, f"page {doc.page}")
        canv.restoreState()

    def afterFlowable(self, flowable: Any) -> None:
        h = getattr(flowable, "_wc_heading", None)
        if h is None:
            return
        level, text, key = h
        self.canv.bookmarkPage(key)
        self.canv.addOutlineEntry(text, key, level=level - 1, closed=level > 1)
        if level <= 1:
            self.notify("TOCEntry", (level - 1, xml_escape(text), self.page, key))  # the TOC parses markup


def _heading(level: int, text: str, key: str, st: dict[str, ParagraphStyle], n: int) -> Paragraph:
    key = key or f"h{n}"
    key = re.sub(r"[^A-Za-z0-9_.-]", "_", key) + f"_{n}"
    p = Paragraph(inline(text), st[f"h{min(level, 3)}"])
    p._wc_heading = (level, plain(text), key)
    return p


class _Image(Image):
    """An image that is only decoded and drawn on the final pass of the build
    (the layout passes that settle the table of contents skip it)."""

    def __init__(self, path: str, width: float, height: float, state: dict[str, bool]):
        super().__init__(path, width=width, height=height, lazy=2)
        self._wc_state = state

    def draw(self) -> None:
        if self._wc_state["draw"]:
            super().draw()


def _figure(b: Figure, st: dict[str, ParagraphStyle], state: dict[str, bool]) -> Any:
    from PIL import Image as PILImage

    with PILImage.open(b.path) as im:
        iw, ih = im.size
        dpi = float((im.info.get("dpi") or (150.0, 150.0))[0]) or 150.0
    # one scale for all figures (a 6.4 in wide figure fills the frame), so that
    # their lettering has the same size throughout the report
    scale = FRAME_W / (6.4 * 72.0)
    w = min(FRAME_W, iw / dpi * 72.0 * scale)
    h = w * ih / iw
    hmax = FRAME_H - 40
    if h > hmax:
        w, h = w * hmax / h, hmax
    img = _Image(str(b.path), w, h, state)
    img.hAlign = "CENTER"
    img.keepWithNext = True     # with its caption (and a heading before it)
    return [img, Paragraph(inline(b.caption), st["caption"])]


#: Title-page entries longer than this (characters) are set below the table, not in it.
_LONG_META = 1000


def _title_page(b: TitlePage, st: dict[str, ParagraphStyle]) -> list[Any]:
    f = _fonts()
    flow: list[Any] = [Spacer(1, 45 * mm), Paragraph(inline(b.title), st["title"]),
                       Paragraph(inline(b.subtitle), st["subtitle"])]
    key = ParagraphStyle("tk", fontName=f["bold"], fontSize=10, leading=14, textColor=MUTED)
    val = ParagraphStyle("tv", fontName=f["regular"], fontSize=10, leading=14, textColor=INK)
    # a long entry (a machine note of a few thousand characters) would make one table row
    # taller than the page: it follows the verdict as paragraphs, which can break across pages
    short = [(k, v) for k, v in b.meta if len(plain(v)) <= _LONG_META]
    long_ = [(k, v) for k, v in b.meta if len(plain(v)) > _LONG_META]
    rows = [[Paragraph(inline(k), key), Paragraph(inline(v), val)] for k, v in short]
    tbl = RLTable(rows, colWidths=[42 * mm, FRAME_W - 42 * mm], hAlign="LEFT")
    tbl.setStyle(TableStyle([("VALIGN", (0, 0), (-1, -1), "TOP"),
                             ("LINEABOVE", (0, 0), (-1, 0), 0.8, ACCENT),
                             ("LINEBELOW", (0, -1), (-1, -1), 0.8, ACCENT),
                             ("TOPPADDING", (0, 0), (-1, -1), 4),
                             ("BOTTOMPADDING", (0, 0), (-1, -1), 4)]))
    flow += [tbl, Paragraph(inline(b.verdict), st["verdict"])]
    for k, v in long_:
        flow += [Spacer(1, 4), Paragraph(inline(k), key), Paragraph(inline(v), val)]
    return flow


def _story(blocks: list[Block], st: dict[str, ParagraphStyle],
           draw_images: bool) -> tuple[list[Any], TableOfContents | None]:
    state = {"draw": draw_images}
    flow: list[Any] = []
    toc: TableOfContents | None = None
    for n, b in enumerate(blocks):
        if isinstance(b, TitlePage):
            flow.append(NextPageTemplate("body"))     # a title page that runs over continues as body
            flow += _title_page(b, st)
            flow.append(RLPageBreak())
            # table of contents on the page after the title
            flow.append(Paragraph("Contents", st["h1"]))
            toc = TableOfContents(levelStyles=[st["toc1"], st["toc2"]], dotsMinLevel=0)
            flow.append(toc)
            flow.append(RLPageBreak())
        elif isinstance(b, Heading):
            if b.level >= 2:
                flow.append(CondPageBreak(60 * mm if b.level == 2 else 30 * mm))
            flow.append(_heading(b.level, b.text, b.key, st, n))
        elif isinstance(b, Para):
            flow.append(Paragraph(inline(b.text), st.get(b.style, st["body"])))
        elif isinstance(b, Bullets):
            for k, it in enumerate(b.items):
                if b.level(k) == 0:
                    flow.append(Paragraph(inline(it), st["bullet"], bulletText="•"))
                else:  # the notes nest one level in practice; deeper items share its indent
                    flow.append(Paragraph(inline(it), st["bullet_nested"], bulletText="–"))
            flow.append(Spacer(1, 4))
        elif isinstance(b, Code):
            txt = html.escape(_plain_font_text(b.text), quote=False).replace("\n", "<br/>")
            flow.append(Paragraph(txt, st["code"]))
        elif isinstance(b, Table):
            flow += _rl_table(b, st)
        elif isinstance(b, Figure):
            flow += _figure(b, st, state)
        elif isinstance(b, PageBreak):
            while flow and isinstance(flow[-1], Spacer):
                flow.pop()
            if flow and not isinstance(flow[-1], (RLPageBreak, PageBreakIfNotEmpty)):
                flow.append(PageBreakIfNotEmpty())
    if toc is None:
        flow.insert(0, NextPageTemplate("body"))
    return flow, toc


def render_pdf(blocks: list[Block], out: Path, footer: str) -> Path:
    st = _styles()
    meta = dict(title="wcmps validation report", author="wcmps",
                subject="Validation of the wcmps MPS solver")
    # layout passes without images (in memory) until the table of contents has
    # settled, then one pass with the same layout that draws the figures
    draft, toc_draft = _story(blocks, st, draw_images=False)
    _Doc(io.BytesIO(), footer, **meta).multiBuild(draft, maxPasses=8)
    final, toc_final = _story(blocks, st, draw_images=True)
    if toc_draft is not None and toc_final is not None:
        toc_final._entries = list(toc_draft._entries)
    out.parent.mkdir(parents=True, exist_ok=True)
    with part_file(out) as tmp:
        _Doc(str(tmp), footer, **meta).multiBuild(final, maxPasses=8)
    return out

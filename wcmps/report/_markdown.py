"""Markdown writer for the report blocks (GitHub-flavoured tables)."""
from __future__ import annotations

from ._doc import (Block, Bullets, Code, Figure, Heading, PageBreak, Para, Table,
                   TitlePage, md_escape_cell)


def _table(t: Table) -> list[str]:
    out: list[str] = []
    if t.title:
        out += [f"**{t.title}**", ""]
    ncol = len(t.header)
    align = [("---:" if (k < len(t.numeric) and t.numeric[k]) else ":---") for k in range(ncol)]
    out.append("| " + " | ".join(md_escape_cell(h) for h in t.header) + " |")
    out.append("|" + "|".join(align) + "|")
    for row in t.rows:
        cells = [md_escape_cell(c) for c in row] + [""] * (ncol - len(row))
        out.append("| " + " | ".join(cells) + " |")
    if t.note:
        out += ["", f"*{t.note}*"]
    return out


def _fence(text: str) -> str:
    fence = "```"
    while fence in text:
        fence += "`"
    return fence


def render_markdown(blocks: list[Block]) -> str:
    lines: list[str] = []
    for b in blocks:
        if isinstance(b, TitlePage):
            lines += [f"# {b.title}", "", f"*{b.subtitle}*", ""]
            lines += [f"- **{k}:** {v}" for k, v in b.meta]
            lines += ["", f"**Result:** {b.verdict}."]
        elif isinstance(b, Heading):
            lines.append("#" * (b.level + 1) + " " + b.text)
        elif isinstance(b, Para):
            if b.style == "warning":
                lines.append("> " + b.text)
            elif b.style == "note":
                lines.append(b.text if "*" in b.text else f"*{b.text}*")
            else:
                lines.append(b.text)
        elif isinstance(b, Bullets):
            lines += ["  " * b.level(k) + f"- {it}" for k, it in enumerate(b.items)]
        elif isinstance(b, Code):
            f = _fence(b.text)
            lines += [f + "sh", b.text, f]
        elif isinstance(b, Table):
            lines += _table(b)
        elif isinstance(b, Figure):
            alt = b.caption.replace("[", "(").replace("]", ")").replace("`", "")
            lines += [f"![{alt}]({b.rel})", "", f"*{b.caption}*"]
        elif isinstance(b, PageBreak):
            continue
        lines.append("")
    return "\n".join(lines).rstrip() + "\n"

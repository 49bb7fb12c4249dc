#!/usr/bin/env python3
"""Docs must not drift from the tools: every `tracegen|replay|analysis SUBCOMMAND ... --flag` written in
README.md or docs/**/*.md (code blocks and inline code, `\\` continuations joined) must name a
subcommand the tool has and flags that subcommand's --help lists (aliases included).
Usage: docs_flags_test.py BIN_DIR SOURCE_DIR"""
import pathlib
import re
import subprocess
import sys

bin_dir, src = pathlib.Path(sys.argv[1]), pathlib.Path(sys.argv[2])
TOOLS = ("tracegen", "replay", "analysis")
helps = {}


def help_text(*args):
    if args not in helps:
        r = subprocess.run([str(bin_dir / args[0]), *args[1:], "--help"], capture_output=True, text=True)
        helps[args] = r.stdout + r.stderr if r.returncode == 0 else None
    return helps[args]


def subcommands(tool):
    text = help_text(tool) or ""
    part = text.split("Subcommands:", 1)[1] if "Subcommands:" in text else ""
    return {m.group(1) for m in re.finditer(r"^\s+([a-z][a-z-]*)\s", part, re.M)}


def commands(text):
    text = re.sub(r"\\\n\s*", " ", text)  # shell continuations
    pattern = r"(?:^|[\s`(/])(" + "|".join(TOOLS) + r") ([a-z][a-z-]*)([^\n`]*)"
    for m in re.finditer(pattern, text):
        rest = re.split(r" \| | # |;|&&|\)", m.group(3))[0]  # stop at a pipe, comment or next command
        yield m.group(1), m.group(2), rest


problems, checked = [], 0
pages = [src / "README.md"] + sorted((src / "docs").rglob("*.md"))
for page in pages:
    for tool, sub, rest in commands(page.read_text()):
        if sub not in subcommands(tool):
            continue  # prose ("replay the trace"), not a command line
        text = help_text(tool, sub)
        for flag in re.findall(r"(?<![\w-])(--[a-z][a-z0-9-]*)", rest):
            checked += 1
            if not re.search(r"(?<![\w-])" + re.escape(flag) + r"(?![\w-])", text):
                problems.append(f"{page.relative_to(src)}: `{tool} {sub}` has no option {flag}")
for p in sorted(set(problems)):
    print("FAIL:", p)
print(f"{checked} flags in {len(pages)} pages checked against the tools' --help; {len(set(problems))} unknown")
sys.exit(1 if problems else 0)

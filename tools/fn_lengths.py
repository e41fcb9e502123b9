#!/usr/bin/env python3
"""Lists the Rust functions longer than a limit, and the files longer than another.

A function's length runs from its `fn` line to its closing brace (braces matched after
string and character literals and line comments are blanked out). Unit tests are exempt
(files named tests.rs, and everything after a `#[cfg(test)]` that opens `mod tests`), and
so is the SIMD kernel (stokes/kernel.rs) from the file limit. Exit status 1 if anything is
over a limit.

usage: fn_lengths.py [--function 120] [--file 700] DIR_OR_FILE...
"""
import argparse
import os
import re
import sys

FN = re.compile(r'^\s*(pub(\([^)]*\))?\s+)?(const\s+)?(async\s+)?(unsafe\s+)?(extern\s+"C"\s+)?fn\s+(\w+)')


def blank(line):
    line = re.sub(r'"(\\.|[^"\\])*"', '""', line)
    line = re.sub(r"'(\\.|[^'\\])'", "''", line)
    i = line.find('//')
    return line if i < 0 else line[:i]


def code_lines(path):
    lines = open(path, encoding='utf-8').read().split('\n')
    for i, line in enumerate(lines):
        if line.strip().startswith('#[cfg(test)]') and i + 1 < len(lines) \
                and lines[i + 1].strip().startswith('mod tests'):
            return lines[:i]
    return lines


def functions(lines):
    for i, line in enumerate(lines):
        m = FN.match(line)
        if not m:
            continue
        depth, started = 0, False
        for j in range(i, len(lines)):
            s = blank(lines[j])
            depth += s.count('{') - s.count('}')
            started = started or '{' in s
            if started and depth <= 0:
                yield m.group(7), i + 1, j - i + 1
                break
            if not started and s.rstrip().endswith(';'):
                break


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument('--function', type=int, default=120)
    ap.add_argument('--file', type=int, default=700)
    ap.add_argument('paths', nargs='+')
    args = ap.parse_args()
    files = []
    for p in args.paths:
        if p.endswith('.rs'):
            files.append(p)
        for d, _, fs in os.walk(p):
            files += [os.path.join(d, f) for f in fs if f.endswith('.rs')]
    over = []
    for f in sorted(files):
        if os.path.basename(f) == 'tests.rs':
            continue
        lines = code_lines(f)
        total = len(open(f, encoding='utf-8').read().split('\n')) - 1
        if total > args.file and not f.endswith(os.path.join('stokes', 'kernel.rs')):
            over.append(f'{f}: {total} lines (limit {args.file})')
        for name, line, n in functions(lines):
            if n > args.function:
                over.append(f'{f}:{line}: fn {name} is {n} lines (limit {args.function})')
    longest = max((n for f in files if os.path.basename(f) != 'tests.rs'
                   for _, _, n in functions(code_lines(f))), default=0)
    print(f'{len(files)} files; longest function {longest} lines; '
          f'{len(over)} over the limits')
    for o in over:
        print('  ' + o)
    sys.exit(1 if over else 0)


if __name__ == '__main__':
    main()

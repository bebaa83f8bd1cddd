#!/usr/bin/env python3
"""Lists the functions longer than LIMIT lines: tools/function_lengths.py LIMIT FILE...

A line counts from the first line of the signature to the closing brace. A brace-depth scan that
skips comments, strings, raw strings and character literals takes a `{` opened at namespace or
class scope as a function body when the text before it ends in `)`, a trailing qualifier (const,
noexcept, override, final, a trailing return type) or a constructor initializer list."""
import re
import sys


CONTROL = re.compile(r'\b(if|for|while|switch|catch|do|else)\s*$')

def strip(src):
    out, i, n = [], 0, len(src)
    while i < n:
        c = src[i]
        if src.startswith('//', i):
            j = src.find('\n', i); j = n if j < 0 else j
            out.append(' ' * (j - i)); i = j
        elif src.startswith('/*', i):
            j = src.find('*/', i + 2); j = n if j < 0 else j + 2
            out.append(''.join(ch if ch == '\n' else ' ' for ch in src[i:j])); i = j
        elif src.startswith('R"', i):
            m = re.match(r'R"([^(]*)\(', src[i:])
            end = src.find(')' + m.group(1) + '"', i)
            j = end + len(m.group(1)) + 2
            out.append(''.join(ch if ch == '\n' else ' ' for ch in src[i:j])); i = j
        elif c in '"\'':
            j = i + 1
            while j < n and src[j] != c:
                j += 2 if src[j] == '\\' else 1
            out.append(c + ' ' * (j - i - 1) + c); i = j + 1
        else:
            out.append(c); i += 1
    return ''.join(out)

def functions(path):
    src = strip(open(path, encoding='utf-8', errors='replace').read())
    # preprocessor lines do not count
    src = re.sub(r'(?m)^[ \t]*#.*$', lambda m: ' ' * len(m.group(0)), src)
    stack = []  # 'scope' (namespace/class/enum/other braces at scope level) or ('func', start)
    last_stmt_end = 0
    for i, c in enumerate(src):
        if c == '{':
            in_func = any(s != 'scope' for s in stack)
            if in_func:
                stack.append('inner'); continue
            head = src[last_stmt_end:i]
            h = head.strip()
            is_func = False
            if h and not re.search(r'\b(namespace|class|struct|union|enum)\b[^()]*$', h) \
                    and not h.endswith('=') and not CONTROL.search(h):
                if re.search(r'\)\s*(const|noexcept|override|final|mutable|->[^{]*|\s)*$', h) or \
                   re.search(r'\)\s*:\s*.*$', h, re.S):
                    is_func = True
            if is_func:
                start = last_stmt_end + (len(head) - len(head.lstrip()))
                stack.append(('func', start, h))
            else:
                stack.append('scope')
            last_stmt_end = i + 1
        elif c == '}':
            top = stack.pop() if stack else 'scope'
            if isinstance(top, tuple):
                start = top[1]
                l0 = src.count('\n', 0, start) + 1
                l1 = src.count('\n', 0, i) + 1
                name = re.sub(r'\s+', ' ', top[2].split('(')[0]).split(' ')[-1]
                yield (l1 - l0 + 1, l0, name)
            if not any(s != 'scope' for s in stack):
                last_stmt_end = i + 1
        elif c == ';' and not any(s != 'scope' for s in stack):
            last_stmt_end = i + 1

limit = int(sys.argv[1])
for path in sys.argv[2:]:
    for length, line, name in functions(path):
        if length > limit:
            print(f'{path}:{line}: {name}: {length} lines')

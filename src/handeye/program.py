"""The robot program language of the paper (section 5).

"The robot program has a tree structure, similar to the S-expression in LISP.
... the terminal set for this problem is { s+, s-, e+, e-, w+, w-, hit?, see?,
inc?, dec?, out? }. A set of functions is {if-and, if-or, if-not}."

A program is a flat prefix array of opcodes (``numpy.int8``) with an arity
table, as gplearn keeps its programs: fast to evaluate with an explicit stack,
simple to store and to send between processes. No ``eval`` of generated code.
"""

from __future__ import annotations

import re

import numpy as np
from numba import njit

TERMINALS = ("s+", "s-", "e+", "e-", "w+", "w-", "hit?", "see?", "inc?", "dec?", "out?")
FUNCTIONS = ("if-and", "if-or", "if-not")
SYMBOLS = TERMINALS + FUNCTIONS
OPCODE = {name: code for code, name in enumerate(SYMBOLS)}
ARITY = np.array([0] * len(TERMINALS) + [4, 4, 3], dtype=np.int8)

_ARITY_LIST = ARITY.tolist()
MOTION_OPS = tuple(range(6))  # s+ s- e+ e- w+ w-
IF_AND, IF_OR, IF_NOT = OPCODE["if-and"], OPCODE["if-or"], OPCODE["if-not"]
FIRST_FUNCTION = len(TERMINALS)


class ProgramError(ValueError):
    """A program that cannot be read; the message says where and why."""


def is_valid(program: np.ndarray) -> bool:
    """True when the prefix array is exactly one complete tree."""
    need = 1
    for code in program:
        if need == 0 or not 0 <= code < len(SYMBOLS):
            return False
        need += int(ARITY[code]) - 1
    return need == 0 and len(program) > 0


def subtree_end(program: np.ndarray, start: int) -> int:
    """Index just past the subtree that starts at ``start``."""
    need = 1
    i = start
    while need:
        need += int(ARITY[program[i]]) - 1
        i += 1
    return i


@njit(cache=True)
def _ends_into(codes, start, stop, out):
    """Subtree ends of the program ``codes[start:stop]`` into ``out[start:stop]`` (absolute indices)."""
    _ends_with(codes, start, stop, out, np.empty(stop - start + 1, np.int64))


@njit(cache=True)
def _ends_with(codes, start, stop, out, stack):
    """:func:`_ends_into` with a scratch ``stack`` of the caller's (at least ``stop - start + 1`` long; a hot loop's, reused)."""
    top = 0
    for i in range(stop - 1, start - 1, -1):
        arity = ARITY[codes[i]]
        if arity == 0:
            out[i] = i + 1
        else:
            last = i + 1
            for _ in range(arity):
                top -= 1
                last = stack[top]
            out[i] = last
        stack[top] = out[i]
        top += 1


def subtree_ends(program: np.ndarray) -> np.ndarray:
    """(n,) for every node, the index just past its subtree (one backward pass)."""
    program = np.asarray(program, dtype=np.int8)
    ends = np.empty(len(program), dtype=np.int64)
    _ends_into(program, 0, len(program), ends)
    return ends


def depth(program: np.ndarray) -> int:
    """Depth of the tree (a lone terminal has depth 1)."""
    best = 0
    stack = [1]  # remaining children at each open level
    level = 0
    for code in program:
        level = len(stack)
        best = max(best, level)
        stack[-1] -= 1
        if ARITY[code]:
            stack.append(int(ARITY[code]))
        while stack and stack[-1] == 0:
            stack.pop()
    return best


@njit(cache=True)
def _closings(codes, out):
    """``out[i]``: how many lists the symbol ``codes[i]`` of a prefix program closes (0 for a function's head;
    for a terminal, the lists it is the last argument of, innermost first); False when the symbols are not
    exactly one whole tree (then :func:`_to_sexpr_walk` prints them, symbol by symbol)."""
    waiting = np.empty(codes.shape[0] + 1, np.int64)  # arguments still to come at each open list
    top = 0
    for i in range(codes.shape[0]):
        code = codes[i]
        if code < 0 or code >= ARITY.shape[0]:
            return False
        arity = ARITY[code]
        if arity:
            waiting[top] = arity
            top += 1
            out[i] = 0
            continue
        closed = 0
        while top:
            waiting[top - 1] -= 1
            if waiting[top - 1]:
                break
            top -= 1
            closed += 1
        out[i] = closed
        if top == 0 and i != codes.shape[0] - 1:
            return False
    return top == 0


_HEADS = ["(" + name if arity else name for name, arity in zip(SYMBOLS, ARITY.tolist())]


def to_sexpr(program: np.ndarray) -> str:
    """The S-expression text of a program, e.g. ``(if-not see? (if-and inc? hit? s- e+) w+)``."""
    codes = np.asarray(program)
    if codes.dtype == np.int8 and codes.ndim == 1 and codes.size:
        closes = np.empty(codes.size, np.int64)
        if _closings(codes, closes):
            heads = _HEADS
            return " ".join([heads[c] + ")" * k if k else heads[c] for c, k in zip(codes.tolist(), closes.tolist())])
    return _to_sexpr_walk(codes)


def _to_sexpr_walk(program: np.ndarray) -> str:
    """:func:`to_sexpr` symbol by symbol, for anything but one whole tree of int8 opcodes (what it prints of a
    part of a tree, or the error it raises, is this walk's)."""
    words: list[str] = []
    waiting: list[int] = []  # arguments still to come at each open list
    for code in np.asarray(program).tolist():
        name = SYMBOLS[code]
        arity = _ARITY_LIST[code]
        if arity:
            words.append("(" + name)
            waiting.append(arity)
            continue
        words.append(name)
        while waiting:  # a finished argument may finish its list, and that list its parent's
            waiting[-1] -= 1
            if waiting[-1]:
                break
            waiting.pop()
            words[-1] += ")"
    return " ".join(words)


def shown(symbol: str) -> str:
    """A symbol as an error message shows it: characters that would print invisibly
    (control bytes, zero-width marks) escaped as Python writes them (``\\x07``)."""
    return "".join(c if c.isprintable() else repr(c)[1:-1] for c in symbol)


_TOKEN = re.compile(r"[()]|[^\s();]+")  # \s is str.isspace's whitespace, as the reader's
_TERMINAL_CODES = {name: OPCODE[name] for name in TERMINALS}
_FUNCTION_CODES = {name: OPCODE[name] for name in FUNCTIONS}


def _parse_plain(text: str) -> list[int] | None:
    """The opcodes of a text without comments that is one well-formed program, from a regular expression's
    tokens; None for any other text (the full reader then says where and why). It takes the texts the full
    reader takes, and reads them the same (tests/gp/test_program.py holds the two equal)."""
    codes: list[int] = []
    need = [1]  # arguments still to come at each open level; the bottom one is the whole program
    terminals, functions = _TERMINAL_CODES, _FUNCTION_CODES
    head = False  # the token before was '(': a function's name must follow
    for token in _TOKEN.findall(text):
        if head:
            code = functions.get(token)
            if code is None:
                return None
            codes.append(code)
            need.append(_ARITY_LIST[code])
            head = False
        elif token == "(":
            if not need[-1]:
                return None
            need[-1] -= 1
            head = True
        elif token == ")":
            if need[-1] or len(need) == 1:
                return None
            need.pop()
        else:
            code = terminals.get(token)
            if code is None or not need[-1]:
                return None
            need[-1] -= 1
            codes.append(code)
    return codes if need == [0] and not head else None


def parse(text: str, source: str = "<program>", first_line: int = 1) -> np.ndarray:
    """Read an S-expression into a prefix array; :class:`ProgramError` says where and why (``source:line:column``,
    the text's first line numbered ``first_line``: a line of a longer file)."""
    if ";" not in text:
        codes = _parse_plain(text)
        if codes is not None:
            return np.array(codes, dtype=np.int8)
    return _parse_read(text, source, first_line)


def _parse_read(text: str, source: str, first_line: int = 1) -> np.ndarray:
    """:func:`parse` character by character: comments, and the message of every error, with its place."""
    tokens: list[tuple[str, int]] = []
    i = 0
    while i < len(text):
        ch = text[i]
        if ch.isspace():
            i += 1
        elif ch in "()":
            tokens.append((ch, i))
            i += 1
        elif ch == ";":  # a comment to the end of the line
            while i < len(text) and text[i] != "\n":
                i += 1
        else:
            j = i
            while j < len(text) and not text[j].isspace() and text[j] not in "();":
                j += 1
            tokens.append((text[i:j], i))
            i = j

    def where(pos: int) -> str:
        line = text.count("\n", 0, pos) + first_line
        col = pos - (text.rfind("\n", 0, pos) + 1) + 1
        return f"{source}:{line}:{col}"

    if not tokens:
        raise ProgramError(f"{source}: empty program")
    codes: list[int] = []
    k = 0
    open_lists: list[list] = []  # [head, arity, arguments read, position of its '('] of each list being read
    # an explicit stack, not recursion: a program nested thousands of levels deep is read like any other
    while True:
        if open_lists:
            head, arity, got, open_pos = open_lists[-1]
            if got == arity:
                if k >= len(tokens):
                    raise ProgramError(f"{where(open_pos)}: '(' is never closed")
                if tokens[k][0] != ")":
                    raise ProgramError(f"{where(tokens[k][1])}: '{head}' takes {arity} arguments, got more")
                k += 1
                open_lists.pop()
                if not open_lists:
                    break
                open_lists[-1][2] += 1
                continue
            if k < len(tokens) and tokens[k][0] == ")":
                raise ProgramError(f"{where(tokens[k][1])}: '{head}' takes {arity} arguments, got {got}")
        if k >= len(tokens):
            raise ProgramError(f"{where(len(text))}: unexpected end of program")
        token, pos = tokens[k]
        if token == ")":
            raise ProgramError(f"{where(pos)}: unexpected ')'")
        if token == "(":
            k += 1
            if k >= len(tokens):
                raise ProgramError(f"{where(pos)}: '(' is never closed")
            head, head_pos = tokens[k]
            if head == ")":
                raise ProgramError(f"{where(pos)}: empty list '()'; a list must start with one of {', '.join(FUNCTIONS)}")
            if head not in FUNCTIONS:
                if head == "(":
                    raise ProgramError(f"{where(head_pos)}: a list inside a list's first place; a list must start with one of {', '.join(FUNCTIONS)}")
                if head in TERMINALS:
                    raise ProgramError(f"{where(head_pos)}: '{head}' is a terminal and takes no arguments; a list must start with one of {', '.join(FUNCTIONS)}")
                raise ProgramError(f"{where(head_pos)}: unknown function '{shown(head)}' (functions: {', '.join(FUNCTIONS)})")
            codes.append(OPCODE[head])
            k += 1
            open_lists.append([head, int(ARITY[OPCODE[head]]), 0, pos])
            continue
        if token not in TERMINALS:
            hint = f" ('{token}' is a function: write it as ({token} ...))" if token in FUNCTIONS else f" (terminals: {' '.join(TERMINALS)})"
            raise ProgramError(f"{where(pos)}: unknown symbol '{shown(token)}'{hint}")
        codes.append(OPCODE[token])
        k += 1
        if not open_lists:
            break
        open_lists[-1][2] += 1

    if k != len(tokens):
        raise ProgramError(f"{where(tokens[k][1])}: text after the end of the program")
    return np.array(codes, dtype=np.int8)

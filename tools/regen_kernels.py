#!/usr/bin/env python3
"""Regenerate the CGA kernels in cga/include/cga/kernels/ from gaalop_scripts/*.clu with Gaalop.

Usage:
    GAALOP_HOME=/path/to/gaalop-distribution tools/regen_kernels.py [--check] [script.clu ...]

GAALOP_HOME is a Gaalop distribution directory (the one holding starter-1.0.0.jar), built by the
user as the README says. Gaalop runs in double precision; its output is post-processed into one
header per script: an inline function in namespace cga::kernels with typed inputs and outputs
(cga/types.h) instead of 32-element arrays, std:: maths, and a banner with the script's SHA-256,
the Gaalop version and the blade layout. --check regenerates into a temporary directory and fails
if any committed header differs.

Each script declares its interface in comment lines at its top:
    // kernel: composeMotors          name of the generated function
    // computes: ...                  what it computes (one or more lines), copied into the header
    // in: Motor A                    an input: a type of cga/types.h (or double) and a name
    // out: Motor C                   the output; the script assigns it with ?C = ...
A typed input X is spelled X_field in the script (A_e12 is field e12 of A); a double input is
spelled by its name. Gaalop exits 0 even on parse errors, so this tool checks its output itself.
"""
import hashlib
from fractions import Fraction
import itertools
import os
import re
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SCRIPTS = os.path.join(ROOT, "gaalop_scripts")
OUT_DIR = os.path.join(ROOT, "cga", "include", "cga", "kernels")

# Gaalop's blade order for base vectors e1 e2 e3 einf e0: by grade, lexicographic inside a grade.
BASE = ["e1", "e2", "e3", "einf", "e0"]
BLADES = ["^".join(c) or "1" for g in range(6) for c in itertools.combinations(BASE, g)]

# Fields of each type in cga/types.h, in declaration order.
TYPES = {
    "Vec3": ["x", "y", "z"],
    "Point": ["e1", "e2", "e3", "einf", "e0"],
    "Sphere": ["e1", "e2", "e3", "einf", "e0"],
    "Plane": ["e1", "e2", "e3", "einf"],
    "Line": ["e12", "e13", "e1inf", "e23", "e2inf", "e3inf"],
    "LineOpns": ["e12inf", "e13inf", "e1inf0", "e23inf", "e2inf0", "e3inf0"],
    "Motor": ["s", "e12", "e13", "e23", "e1inf", "e2inf", "e3inf", "e123inf"],
    "Twist": ["e12", "e13", "e23", "e1inf", "e2inf", "e3inf"],
    "Wrench": ["e12", "e13", "e23", "e10", "e20", "e30"],
}
VEC3_BLADES = {"x": "e1", "y": "e2", "z": "e3"}
MATH = {"sqrt": "std::sqrt", "sqrtf": "std::sqrt", "fabs": "std::abs", "abs": "std::abs",
        "sin": "std::sin", "cos": "std::cos", "sinf": "std::sin", "cosf": "std::cos",
        "atan2": "std::atan2", "exp": "std::exp", "pow": "std::pow"}


class RegenError(Exception):
    pass


def field_blade(type_name, field):
    """The blade a field of a type holds: s -> 1, e12inf -> e1^e2^einf, e10 -> e1^e0."""
    if type_name == "Vec3":
        return VEC3_BLADES[field]
    if field == "s":
        return "1"
    rest, parts = field[1:], []
    while rest:
        if rest.startswith("inf"):
            parts.append("einf")
            rest = rest[3:]
        elif rest[0] in "123":
            parts.append("e" + rest[0])
            rest = rest[1:]
        elif rest[0] == "0":
            parts.append("e0")
            rest = rest[1:]
        else:
            raise RegenError(f"cannot read the blade of field {type_name}::{field}")
    return "^".join(parts)


def parse_interface(path, text):
    iface = {"kernel": None, "computes": [], "in": [], "out": None}
    for line in text.splitlines():
        m = re.match(r"\s*//\s*(kernel|computes|in|out):\s*(.*)$", line)
        if m:
            key, value = m.group(1), m.group(2).strip()
            if key == "kernel":
                iface["kernel"] = value
            elif key == "computes":
                iface["computes"].append(value)
            else:
                parts = value.split()
                if len(parts) != 2 or (parts[0] not in TYPES and parts[0] != "double"):
                    raise RegenError(f"{path}: bad '{key}:' line '{value}' (want '<Type> <name>')")
                if key == "in":
                    iface["in"].append(tuple(parts))
                else:
                    iface["out"] = tuple(parts)
        elif re.match(r"\s*//\s+\S", line) and iface["computes"] and not iface["in"]:
            iface["computes"].append(line.strip()[2:].strip())  # continuation of computes:
    if not iface["kernel"] or not iface["out"] or not iface["computes"]:
        raise RegenError(f"{path}: needs '// kernel:', '// computes:' and '// out:' lines")
    return iface


def run_gaalop(gaalop_home, script, workdir):
    jar = os.path.join(gaalop_home, "starter-1.0.0.jar")
    if not os.path.isfile(jar):
        raise RegenError(f"GAALOP_HOME={gaalop_home} has no starter-1.0.0.jar")
    cmd = ["java", "-jar", jar, "--cli", "-i", script, "-o", workdir,
           "--spec", "de.gaalop.cpp.Plugin:useDouble=true,de.gaalop.cpp.Plugin:standalone=true"]
    proc = subprocess.run(cmd, cwd=gaalop_home, capture_output=True, text=True)
    log = proc.stdout + proc.stderr
    out = os.path.join(workdir, os.path.splitext(os.path.basename(script))[0] + ".c")
    # Gaalop reports parse and compile errors as exceptions but exits 0: look for them.
    errors = [l for l in log.splitlines() if re.search(r"Exception|Error|error:", l)]
    if proc.returncode != 0 or errors or not os.path.isfile(out) or os.path.getsize(out) == 0:
        detail = "\n".join(errors[:10]) or log[-2000:]
        raise RegenError(f"Gaalop failed on {os.path.relpath(script, ROOT)}:\n{detail}")
    with open(out) as f:
        return f.read()


# --- Combining like terms ---------------------------------------------------------------------
#
# Gaalop (without Maxima) leaves products unsimplified: S e0 ~S comes out as
# SO_1 * s + ... + s * (-e1inf) + ..., where SO_1 = -e1inf, i.e. the same product twice. The
# post-processor expands each expression as a polynomial in its inputs (exact rational
# coefficients), inlines intermediates that are a single term, and adds up like terms. Function
# calls and divisions by non-constants are kept as opaque factors. This changes no value beyond
# round-off; the kernel tests check every kernel against the reference algebra.

_TOKEN = re.compile(r"\s*(?:(\d+\.\d*(?:[eE][-+]?\d+)?|\d+(?:[eE][-+]?\d+)?)|(\w+\[\d+\]|[A-Za-z_]\w*)|(.))")


class _Parser:
    def __init__(self, text, inline):
        self.tokens = [m.groups() for m in _TOKEN.finditer(text) if any(m.groups())]
        self.i = 0
        self.inline = inline

    def peek(self):
        return self.tokens[self.i] if self.i < len(self.tokens) else (None, None, None)

    def take(self, op=None):
        t = self.peek()
        if op is not None and t[2] != op:
            raise RegenError(f"cannot parse Gaalop expression near token {self.i}: expected '{op}'")
        self.i += 1
        return t

    def expr(self):
        p = self.term()
        while self.peek()[2] in ("+", "-"):
            op = self.take()[2]
            q = self.term()
            p = _add(p, q if op == "+" else _scale(q, Fraction(-1)))
        return p

    def term(self):
        p = self.unary()
        while self.peek()[2] in ("*", "/"):
            op = self.take()[2]
            q = self.unary()
            if op == "*":
                p = _mul(p, q)
            elif set(q) == {()}:
                p = _scale(p, 1 / q[()])
            else:
                p = {(f"({_emit(p)}) / ({_emit(q)})",): Fraction(1)}
        return p

    def unary(self):
        if self.peek()[2] == "-":
            self.take()
            return _scale(self.unary(), Fraction(-1))
        if self.peek()[2] == "+":
            self.take()
            return self.unary()
        return self.primary()

    def primary(self):
        num, name, op = self.take()
        if num is not None:
            return {(): Fraction(num)}
        if name is not None:
            if self.peek()[2] == "(":  # a function call: an opaque factor
                self.take("(")
                args = [self.expr()]
                while self.peek()[2] == ",":
                    self.take()
                    args.append(self.expr())
                self.take(")")
                return {(f"{name}({', '.join(_emit(a) for a in args)})",): Fraction(1)}
            return self.inline.get(name, {(name,): Fraction(1)})
        if op == "(":
            p = self.expr()
            self.take(")")
            return p
        raise RegenError(f"cannot parse Gaalop expression: unexpected '{op}'")


def _add(p, q):
    r = dict(p)
    for k, v in q.items():
        r[k] = r.get(k, Fraction(0)) + v
        if r[k] == 0:
            del r[k]
    return r


def _scale(p, c):
    return {k: v * c for k, v in p.items() if v * c != 0}


def _mul(p, q):
    r = {}
    for k1, v1 in p.items():
        for k2, v2 in q.items():
            k = tuple(sorted(k1 + k2))
            r[k] = r.get(k, Fraction(0)) + v1 * v2
            if r[k] == 0:
                del r[k]
    return r


def _number(c):
    f = float(c)
    if Fraction(f) != c:
        raise RegenError(f"coefficient {c} is not exact in double precision")
    return repr(f)


def _emit(p):
    """C++ text of a polynomial; a common |coefficient| is factored out."""
    if not p:
        return "0.0"
    mags = {abs(v) for v in p.values()}
    common = mags.pop() if len(mags) == 1 else Fraction(1)
    parts = []
    for k, v in p.items():
        c = v / common
        factors = list(k)
        if abs(c) != 1 or not factors:
            factors.insert(0, _number(abs(c)))
        parts.append(("-" if c < 0 else "+", " * ".join(factors)))
    text = ("-" if parts[0][0] == "-" else "") + parts[0][1]
    for sign, t in parts[1:]:
        text += f" {sign} {t}"
    if common != 1:
        text = f"{_number(common)} * ({text})" if len(parts) > 1 else f"{_number(common)} * {text}"
    return text


def simplify(assignments, outputs):
    """assignments: [(var, idx, expr)] in order. Returns the same with expressions rewritten,
    single-term intermediates inlined and intermediates nobody reads dropped."""
    inline, polys = {}, []
    for var, idx, expr in assignments:
        p = _Parser(expr, inline).expr()
        name = f"{var}[{idx}]"
        if var not in outputs and len(p) <= 1:
            inline[name] = p if p else {(): Fraction(0)}
        polys.append((var, idx, p))
    kept = [(v, i, p) for v, i, p in polys if v in outputs or f"{v}[{i}]" not in inline]
    while True:  # drop intermediates no one reads
        text = " ".join(_emit(p) for _, _, p in kept)
        live = [(v, i, p) for v, i, p in kept if v in outputs or re.search(rf"\b{v}\[{i}\]", text)]
        if len(live) == len(kept):
            break
        kept = live
    return [(v, i, _emit(p)) for v, i, p in kept]


def translate(path, iface, code):
    """Turn Gaalop's C function into the body of a typed inline function."""
    m = re.search(r"void\s+\w+\s*\(([^)]*)\)\s*\{(.*)\}", code, re.S)
    if not m:
        raise RegenError(f"{path}: unexpected Gaalop output:\n{code[:500]}")
    params = [p.strip().split()[-1] for p in m.group(1).split(",")]
    body = m.group(2)
    out_type, out_name = iface["out"]
    if not params or not params[-1].startswith(out_name + "["):
        raise RegenError(f"{path}: Gaalop's last parameter is {params[-1]}, not the output {out_name}")

    # Map each Gaalop scalar input to a C++ expression.
    names = {}
    for t, n in iface["in"]:
        if t == "double":
            names[n] = n
        else:
            for fld in TYPES[t]:
                names[f"{n}_{fld}"] = f"{n}.{fld}"
    for p in params[:-1]:
        if p not in names:
            raise RegenError(f"{path}: Gaalop input '{p}' matches no declared input field")

    def rewrite(expr):
        expr = re.sub(r"\b(\w+)\[(\d+)\]", lambda mm: f"{mm.group(1)}_{mm.group(2)}", expr)
        expr = re.sub(r"\b(\w+)\b(?=\s*\()", lambda mm: MATH.get(mm.group(1), mm.group(1)), expr)
        expr = re.sub(r"\b[A-Za-z_]\w*\b", lambda mm: names.get(mm.group(0), mm.group(0)), expr)
        return expr

    assignments, blades_of = [], {}
    for raw in body.splitlines():
        raw = raw.strip()
        if not raw or re.match(r"(float|double)\s+\w+\[32\]\s*=", raw):
            continue
        am = re.match(r"(\w+)\[(\d+)\]\s*=\s*(.*);\s*//\s*(.*)$", raw)
        if not am:
            raise RegenError(f"{path}: cannot read Gaalop line: {raw}")
        var, idx, expr, comment = am.group(1), int(am.group(2)), am.group(3), am.group(4)
        blade = re.sub(r"[\s()]", "", comment)
        if blade == "1.0":
            blade = "1"
        if BLADES[idx] != blade:
            raise RegenError(f"{path}: blade {idx} is {blade} in Gaalop's output, {BLADES[idx]} here")
        # References to blades never assigned are zero in Gaalop's zero-initialised arrays.
        for ref in re.findall(r"\b(\w+)\[(\d+)\]", expr):
            if (ref[0], int(ref[1])) not in blades_of:
                expr = expr.replace(f"{ref[0]}[{ref[1]}]", "0.0")
        blades_of[(var, idx)] = blade
        assignments.append((var, idx, expr))

    lines, assigned = [], {}
    for var, idx, expr in simplify(assignments, {out_name}):
        assigned[(var, idx)] = True
        lines.append(f"    const double {var}_{idx} = {rewrite(expr)};  // {blades_of[(var, idx)]}")

    if out_type == "double":
        lines.append(f"    return {out_name}_0;" if (out_name, 0) in assigned else "    return 0.0;")
    else:
        lines.append(f"    {out_type} {out_name};")
        for fld in TYPES[out_type]:
            k = BLADES.index(field_blade(out_type, fld))
            value = f"{out_name}_{k}" if (out_name, k) in assigned else "0.0"
            lines.append(f"    {out_name}.{fld} = {value};")
        lines.append(f"    return {out_name};")
    used = "\n".join(lines)
    for t, n in iface["in"]:
        if t == "double" and not re.search(rf"\b{n}\b", used):
            lines.insert(0, f"    (void){n};")
    return lines


def gaalop_version(gaalop_home):
    if os.environ.get("GAALOP_VERSION"):
        return os.environ["GAALOP_VERSION"]
    m = re.search(r"(\d+\.\d+\.\d+(?:\.\d+)?)", os.path.basename(os.path.normpath(gaalop_home)))
    if not m:
        raise RegenError("cannot tell the Gaalop version from GAALOP_HOME's name; set GAALOP_VERSION")
    return m.group(1)


def header_for(script, gaalop_home, workdir):
    with open(script, "rb") as f:
        raw = f.read()
    text = raw.decode("utf-8")
    rel = os.path.relpath(script, ROOT)
    iface = parse_interface(rel, text)
    body = translate(rel, iface, run_gaalop(gaalop_home, script, workdir))
    sig_in = ", ".join(f"double {n}" if t == "double" else f"const {t}& {n}" for t, n in iface["in"])
    out_type = iface["out"][0]
    layout = " ".join(f"{k}:{b}" for k, b in enumerate(BLADES))
    fields = []
    for t, n in iface["in"] + [iface["out"]]:
        if t != "double":
            fields.append(f"//   {t} {n}: " + " ".join(f"{fl}={field_blade(t, fl)}" for fl in TYPES[t]))
    computes = "\n".join(f"// {l}" for l in iface["computes"])
    return f"""// Generated by tools/regen_kernels.py from {rel} with Gaalop.
// Do not edit: edit the script and regenerate (README, "Regenerating the kernels").
//
// script-sha256: {hashlib.sha256(raw).hexdigest()}
// gaalop-version: {gaalop_version(gaalop_home)} (de.gaalop.cpp.Plugin, useDouble=true)
// algebra: cga, base vectors e1 e2 e3 einf e0; blade layout (Gaalop order):
//   {layout}
// fields (type: field=blade):
{chr(10).join(fields)}
//
{computes}
#pragma once

#include <cmath>

#include "cga/types.h"

namespace cga::kernels {{

/// {iface["computes"][0]}
inline {out_type} {iface["kernel"]}({sig_in}) {{
{chr(10).join(body)}
}}

}}  // namespace cga::kernels
"""


def main(argv):
    check = "--check" in argv
    scripts = [a for a in argv if not a.startswith("--")]
    if not scripts:
        scripts = sorted(os.path.join(SCRIPTS, f) for f in os.listdir(SCRIPTS) if f.endswith(".clu"))
    gaalop_home = os.environ.get("GAALOP_HOME")
    if not gaalop_home:
        raise RegenError("set GAALOP_HOME to a Gaalop distribution directory (see README)")
    failed = []
    with tempfile.TemporaryDirectory() as work:
        for script in scripts:
            if not os.path.exists(script) and os.path.exists(os.path.join(SCRIPTS, script)):
                script = os.path.join(SCRIPTS, script)  # a bare name: one of gaalop_scripts/
            script = os.path.abspath(script)
            name = os.path.splitext(os.path.basename(script))[0] + ".h"
            target = os.path.join(OUT_DIR, name)
            header = header_for(script, gaalop_home, work)
            if check:
                old = open(target).read() if os.path.exists(target) else ""
                if old != header:
                    failed.append(name)
                continue
            os.makedirs(OUT_DIR, exist_ok=True)
            with open(target, "w") as f:
                f.write(header)
            print(f"wrote {os.path.relpath(target, ROOT)}")
        if not check:
            kernels = sorted(f for f in os.listdir(OUT_DIR) if f.endswith(".h"))
            with open(os.path.join(OUT_DIR, "..", "kernels.h"), "w") as f:
                f.write("// All Gaalop-generated kernels (cga/kernels/*.h). Written by tools/regen_kernels.py.\n")
                f.write("#pragma once\n\n")
                f.writelines(f'#include "cga/kernels/{k}"\n' for k in kernels)
    if failed:
        raise RegenError("out of date: " + ", ".join(failed))


if __name__ == "__main__":
    try:
        main(sys.argv[1:])
    except RegenError as e:
        print(f"regen_kernels: {e}", file=sys.stderr)
        sys.exit(1)

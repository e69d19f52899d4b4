#!/usr/bin/env python3
"""Writes the member names of every struct of the given IDL files, in order, as a C++ header.

common/base/include/cdhd/common/msg_fields.hpp holds one field list per message; the DDS
layer (common/dds/src/dds_types.cpp) static_asserts each list against this header, so a
member added to (or removed from) an IDL struct and not to its field list fails the build.

Usage: idl_fields.py OUTPUT.hpp FILE.idl...
"""
import re
import sys


def strip(text):
    text = re.sub(r"/\*.*?\*/", " ", text, flags=re.S)
    text = re.sub(r"//[^\n]*", " ", text)
    return re.sub(r"^\s*#[^\n]*", " ", text, flags=re.M)


def structs(path):
    with open(path, encoding="utf-8") as f:
        text = strip(f.read())
    for m in re.finditer(r"\bstruct\s+(\w+)\s*\{(.*?)\}\s*;", text, flags=re.S):
        name, body = m.group(1), m.group(2)
        members = []
        for decl in body.split(";"):
            decl = re.sub(r"@\w+(\s*\([^)]*\))?", " ", decl).strip()
            if not decl:
                continue
            member = re.search(r"(\w+)\s*(\[[^\]]*\]\s*)*$", decl)
            if member is None:
                sys.exit(f"{path}: struct {name}: cannot read the member of '{decl}'")
            members.append(member.group(1))
        if not members:
            sys.exit(f"{path}: struct {name}: no members found")
        yield name, members


def main():
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    out, sources = sys.argv[1], sys.argv[2:]
    lines = [
        "#pragma once",
        "// Generated at build time by idl/idl_fields.py from " +
        ", ".join(s.rsplit("/", 1)[-1] for s in sources) + ": do not edit.",
        "// Member names of every IDL struct, in order, each followed by a comma; kStructs: the",
        "// structs' names.",
        "",
        "namespace cdhd::idl_fields {",
    ]
    names = []
    for path in sources:
        for name, members in structs(path):
            if name in names:
                sys.exit(f"{path}: struct {name} defined twice")
            names.append(name)
            lines.append(f'inline constexpr char {name}[] = "{",".join(members)},";')
    lines.append(f'inline constexpr char kStructs[] = "{",".join(names)},";')
    lines += ["}  // namespace cdhd::idl_fields", ""]
    with open(out, "w", encoding="utf-8") as f:
        f.write("\n".join(lines))


if __name__ == "__main__":
    main()

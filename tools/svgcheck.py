#!/usr/bin/env python3
"""Checks that SVG files use only static SVG 1.1 features that browsers and librsvg render alike:
well-formed XML, a whitelist of elements and attributes, no CSS, no scripts, no external refs,
no text-layout attributes whose support differs (dominant-baseline, textLength, writing-mode ...)."""
import sys, xml.etree.ElementTree as ET
NS = "{http://www.w3.org/2000/svg}"
ELEMENTS = {"svg", "title", "desc", "rect", "defs", "clipPath", "g", "line", "path", "polyline", "polygon", "circle", "ellipse", "text", "tspan"}
ATTRS = {"xmlns", "width", "height", "viewBox", "font-family", "font-size", "font-weight", "font-style", "fill", "fill-opacity", "stroke",
         "stroke-width", "stroke-dasharray", "stroke-linejoin", "stroke-linecap", "stroke-opacity", "opacity", "x", "y", "x1", "y1", "x2", "y2",
         "cx", "cy", "r", "rx", "ry", "d", "points", "transform", "text-anchor", "clip-path", "id", "class"}
bad = 0
for f in sys.argv[1:]:
    try:
        root = ET.parse(f).getroot()
    except ET.ParseError as e:
        print(f"{f}: not well-formed: {e}"); bad += 1; continue
    probs = set()
    for el in root.iter():
        tag = el.tag.replace(NS, "")
        if tag not in ELEMENTS:
            probs.add(f"element <{tag}>")
        for a in el.attrib:
            if a not in ATTRS:
                probs.add(f"attribute {a} on <{tag}>")
        v = el.attrib.get("clip-path")
        if v and not (v.startswith("url(#") and v.endswith(")")):
            probs.add(f"clip-path {v}")
    ids = {el.attrib["id"] for el in root.iter() if "id" in el.attrib}
    for el in root.iter():
        v = el.attrib.get("clip-path")
        if v and v[5:-1] not in ids:
            probs.add(f"dangling clip-path {v}")
    if probs:
        bad += 1
        print(f"{f}: " + "; ".join(sorted(probs)))
print(f"{len(sys.argv)-1} files checked, {bad} with problems")
sys.exit(1 if bad else 0)

"""Render one frame of a cg export with OVITO, headless (Tachyon).

Usage: python3 render_ovito.py EXPORT OUT.png [FRAME]

Imports the file (extended XYZ or LAMMPS dump) with OVITO, colours the
particles by their y-layer index where the file carries one (else by
height), renders FRAME (default the last) looking down z onto the sheared
x-y cell, and prints as JSON what OVITO found (frames, particle count,
cell, radii, properties) and what the picture holds (the share of pixels
that are not background, the number of distinct colours).
"""

import json
import sys

from ovito.io import import_file
from PIL import Image
from ovito.modifiers import ColorCodingModifier
from ovito.vis import TachyonRenderer, Viewport


def main():
    path, out = sys.argv[1], sys.argv[2]
    pipeline = import_file(path)
    frame = int(sys.argv[3]) if len(sys.argv) > 3 else pipeline.num_frames - 1
    data = pipeline.compute(frame)
    props = list(data.particles.keys())
    colour_by = "layer" if "layer" in props else "Position.Y"
    pipeline.modifiers.append(ColorCodingModifier(property=colour_by, gradient=ColorCodingModifier.Rainbow()))
    data = pipeline.compute(frame)
    pipeline.add_to_scene()
    vp = Viewport(type=Viewport.Type.Ortho, camera_dir=(0, 0, -1))
    vp.zoom_all(size=(1000, 700))
    vp.render_image(size=(1000, 700), filename=out, frame=frame, renderer=TachyonRenderer())
    pixels = list(Image.open(out).convert("RGB").getdata())
    print(
        json.dumps(
            {
                "frames": pipeline.num_frames,
                "particles": data.particles.count,
                "cell": data.cell[:, :3].tolist(),
                "radius": [float(r) for r in data.particles["Radius"]] if "Radius" in props else None,
                "properties": props,
                "drawn": sum(p != (255, 255, 255) for p in pixels) / len(pixels),
                "colours": len(set(pixels)),
            }
        )
    )


if __name__ == "__main__":
    main()

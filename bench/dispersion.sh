#!/usr/bin/env bash
# What ignoring dispersion costs: a ball of Schott SF11 glass (pbrt-v4's `glass-F11`) on a
# floor under a small sphere light, rendered by BDPT at the ball's index at 465, 550 and
# 610 nm (Sellmeier: 1.8134, 1.7912, 1.7815) and at the single index Prism uses for the
# named glass (its d line, 587.6 nm: 1.7847). The blue channel of the 465 nm image, the
# green of 550 and the red of 610 make a three-band dispersive image (RGB channels travel
# independently, so this is what a renderer that locks each path to one band would show);
# the script prints how far Prism's one-index image is from it, per channel, over the
# whole image and over 8 x 8 blocks. Same seed for all four, so their noise is shared.
#
#   bash bench/dispersion.sh [SPP]     (default 256; release build)
set -euo pipefail
cd "$(dirname "$0")/.."
spp=${1:-256}
out=target/dispersion
mkdir -p "$out"
prism=target/release/prism
[ -x "$prism" ] || cargo build --release -q -p prism
for eta in 1.8134 1.7912 1.7815 1.7847; do
  cat > "$out/ball_$eta.pbrt" <<PBRT
LookAt 0 2.2 5  0 0.4 0  0 1 0
Camera "perspective" "float fov" [32]
Film "rgb" "integer xresolution" [128] "integer yresolution" [96]
Sampler "independent" "integer pixelsamples" [$spp]
Integrator "bdpt" "integer maxdepth" [8]
WorldBegin
AttributeBegin
  Translate -1.6 3.2 -0.8
  AreaLightSource "diffuse" "rgb L" [300 300 300]
  Shape "sphere" "float radius" [0.08]
AttributeEnd
Material "diffuse" "rgb reflectance" [0.7 0.7 0.7]
Shape "trianglemesh" "integer indices" [0 1 2 0 2 3] "point3 P" [-4 0 -4  -4 0 4  4 0 4  4 0 -4]
AttributeBegin
  Material "dielectric" "float eta" [$eta]
  Translate 0 0.6 0
  Shape "sphere" "float radius" [0.6]
AttributeEnd
PBRT
  "$prism" render "$out/ball_$eta.pbrt" --seed 1 -o "$out/ball_$eta.pfm" --quiet
done
python3 - "$out" <<'PY'
import struct, sys
d = sys.argv[1]
def pfm(p):
    with open(p, 'rb') as f:
        assert f.readline().strip() == b'PF'
        w, h = map(int, f.readline().split())
        s = float(f.readline())
        fmt = '<' if s < 0 else '>'
        v = struct.unpack(fmt + 'f' * (w * h * 3), f.read(w * h * 12))
    return w, h, v
w, h, blue = pfm(f'{d}/ball_1.8134.pfm')
_, _, green = pfm(f'{d}/ball_1.7912.pfm')
_, _, red = pfm(f'{d}/ball_1.7815.pfm')
_, _, one = pfm(f'{d}/ball_1.7847.pfm')
disp = [0.0] * (w * h * 3)
for i in range(w * h):
    disp[3 * i], disp[3 * i + 1], disp[3 * i + 2] = red[3 * i], green[3 * i + 1], blue[3 * i + 2]
for c, name in enumerate('RGB'):
    a = sum(one[c::3]); b = sum(disp[c::3])
    print(f'mean {name}: one index {a / (w * h):.4f}, three bands {b / (w * h):.4f}, difference {100 * (a / b - 1):+.2f}%')
errs = []
for by in range(h // 8):
    for bx in range(w // 8):
        worst = 0.0
        for c in range(3):
            a = b = 0.0
            for y in range(by * 8, by * 8 + 8):
                for x in range(bx * 8, bx * 8 + 8):
                    a += one[3 * (y * w + x) + c]; b += disp[3 * (y * w + x) + c]
            worst = max(worst, abs(a - b) / max(b, 0.02 * 64))
        errs.append(worst)
errs.sort()
print(f'8 x 8 blocks: median {errs[len(errs) // 2]:.3f}, p90 {errs[len(errs) * 9 // 10]:.3f}, worst {errs[-1]:.3f} (worst channel, relative)')
PY

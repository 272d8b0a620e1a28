#!/usr/bin/env python3
"""Writes the compressed DICOM fixtures of crates/volume/tests/dicom_codecs.rs.

The same 4-slice 64 x 64 CT series (12 bits stored in 16, unsigned, intercept -1024) is
written uncompressed and in every compressed transfer syntax an encoder is at hand for:

  plain/   explicit VR little endian (the reference)
  rle/     RLE lossless            (pydicom's own encoder)
  jpegll/  JPEG lossless SV1       (the small process-14 encoder below: no Python package has one)
  j2k/     JPEG 2000 lossless      (pylibjpeg-openjpeg)
  deflate/ deflated explicit VR LE (pydicom)
  jls/     JPEG-LS lossless        (pyjpegls): refused by Prism, which has no pure-Rust JPEG-LS
  signed_rle/ and signed_plain/: 16-bit signed samples (PixelRepresentation 1), RLE and not
  enhanced_rle.dcm, enhanced_plain.dcm: one Enhanced CT object holding the 4 frames, in a
      shuffled frame order, with per-frame positions and rescale
  two_series/: two series of two slices each

and bad inputs for tests/bad-input/. Run once with a venv holding pydicom, numpy,
pylibjpeg-openjpeg and pyjpegls:

  python3 -m venv /tmp/dcm && /tmp/dcm/bin/pip install pydicom numpy pylibjpeg pylibjpeg-openjpeg pyjpegls
  /tmp/dcm/bin/python crates/volume/tests/dicom/make_fixtures.py
"""

import shutil
import struct
from pathlib import Path

import numpy as np
import pydicom
from pydicom.dataset import Dataset, FileMetaDataset
from pydicom.encaps import encapsulate
from pydicom.sequence import Sequence
from pydicom.uid import (UID, JPEG2000, DeflatedExplicitVRLittleEndian, ExplicitVRBigEndian,
                         ExplicitVRLittleEndian, JPEG2000Lossless, JPEGBaseline8Bit, JPEGLossless,
                         JPEGLosslessSV1, JPEGLSLossless, RLELossless, generate_uid)

HERE = Path(__file__).resolve().parent
BAD = HERE.parents[3] / "tests" / "bad-input"
N, ROWS, COLS = 4, 64, 64
CT = UID("1.2.840.10008.5.1.4.1.1.2")
ENHANCED_CT = UID("1.2.840.10008.5.1.4.1.1.2.1")
SERIES = "1.2.826.0.1.3680043.8.498.24.1"


def stored(k, signed=False):
    """Slice k: distinct per slice and pixel, a smooth part so codecs have structure."""
    y, x = np.mgrid[0:ROWS, 0:COLS]
    v = (x * 37 + y * 11 + k * 311) % 4096 + ((x * y + 5 * k) % 17)
    v = np.clip(v, 0, 4095)
    if signed:
        return (v * 13 - 20000).astype(np.int16)
    return v.astype(np.uint16)


def base(k, signed=False, series=SERIES):
    ds = Dataset()
    ds.SOPClassUID = CT
    ds.SOPInstanceUID = generate_uid()
    ds.StudyInstanceUID = "1.2.826.0.1.3680043.8.498.24"
    ds.SeriesInstanceUID = series
    ds.SeriesDescription = f"test series {series[-1]}"
    ds.Modality = "CT"
    ds.InstanceNumber = N - k
    ds.ImagePositionPatient = [-20.0, -30.0, 10.0 + 2.5 * k]
    ds.ImageOrientationPatient = [1, 0, 0, 0, 1, 0]
    ds.PixelSpacing = [0.75, 0.5]
    ds.SliceThickness = 2.5
    ds.RescaleSlope = 1
    ds.RescaleIntercept = 0 if signed else -1024
    ds.SamplesPerPixel = 1
    ds.PhotometricInterpretation = "MONOCHROME2"
    ds.Rows, ds.Columns = ROWS, COLS
    ds.BitsAllocated = 16
    ds.BitsStored = 16 if signed else 12
    ds.HighBit = ds.BitsStored - 1
    ds.PixelRepresentation = 1 if signed else 0
    ds.PixelData = stored(k, signed).tobytes()
    ds.file_meta = FileMetaDataset()
    ds.file_meta.TransferSyntaxUID = ExplicitVRLittleEndian
    return ds


def save(ds, path, syntax):
    meta = FileMetaDataset()
    meta.MediaStorageSOPClassUID = ds.SOPClassUID
    meta.MediaStorageSOPInstanceUID = ds.SOPInstanceUID
    meta.TransferSyntaxUID = syntax
    ds.file_meta = meta
    path.parent.mkdir(parents=True, exist_ok=True)
    ds.save_as(path, enforce_file_format=True)


def jpeg_lossless(img, precision=12):
    """A JPEG lossless (process 14, first-order prediction, selection value 1) stream."""
    rows, cols = img.shape
    out = bytearray(b"\xff\xd8")
    out += b"\xff\xc3" + struct.pack(">HBHHBBBB", 11, precision, rows, cols, 1, 1, 0x11, 0)
    # Every category 0..16 a 5-bit code (no code is all ones).
    counts = [0] * 16
    counts[4] = 17
    out += b"\xff\xc4" + struct.pack(">HB", 2 + 1 + 16 + 17, 0x00) + bytes(counts) + bytes(range(17))
    out += b"\xff\xda" + struct.pack(">HBBBBBB", 8, 1, 1, 0x00, 1, 0, 0)
    bits, nbits, data = 0, 0, bytearray()

    def put(value, n):
        nonlocal bits, nbits
        for i in range(n - 1, -1, -1):
            bits = (bits << 1) | ((value >> i) & 1)
            nbits += 1
            if nbits == 8:
                data.append(bits)
                if bits == 0xFF:
                    data.append(0)
                bits, nbits = 0, 0

    x = img.astype(np.int64)
    for r in range(rows):
        for c in range(cols):
            if r == 0 and c == 0:
                pred = 1 << (precision - 1)
            elif r == 0:
                pred = x[r, c - 1]
            elif c == 0:
                pred = x[r - 1, c]
            else:
                pred = x[r, c - 1]
            d = (int(x[r, c]) - int(pred)) % 65536
            if d >= 32768:
                d -= 65536
            ssss = 0 if d == 0 else abs(d).bit_length()
            put(ssss, 5)
            if 0 < ssss < 16:
                put(d if d > 0 else d - 1 + (1 << ssss), ssss)
    if nbits:
        put((1 << (8 - nbits)) - 1, 8 - nbits)
    return bytes(out + data + b"\xff\xd9")


def jpeg_baseline(img):
    """An 8-bit baseline JPEG (Pillow), quality 95."""
    import io

    from PIL import Image

    buf = io.BytesIO()
    Image.fromarray(img.astype(np.uint8), mode="L").save(buf, format="JPEG", quality=95)
    return buf.getvalue()


def compressed(ds, syntax, **kw):
    if syntax == JPEGBaseline8Bit:
        ds.PixelData = encapsulate([jpeg_baseline(ds.pixel_array)])
        ds["PixelData"].VR = "OB"
        ds["PixelData"].is_undefined_length = True
    elif syntax in (JPEGLosslessSV1, JPEGLossless):
        frame = jpeg_lossless(ds.pixel_array)
        ds.PixelData = encapsulate([frame])
        ds["PixelData"].VR = "OB"
        ds["PixelData"].is_undefined_length = True
    else:
        ds.compress(syntax, **kw)
    return ds


def eight_bit(ds):
    """The slice as 8 bits stored (values / 16), for the 8-bit codecs."""
    ds.BitsAllocated, ds.BitsStored, ds.HighBit = 8, 8, 7
    ds.PixelData = (np.frombuffer(ds.PixelData, np.uint16).reshape(ROWS, COLS) // 16).astype(np.uint8).tobytes()
    return ds


def series(name, syntax=ExplicitVRLittleEndian, signed=False, bits8=False, **kw):
    d = HERE / name
    shutil.rmtree(d, ignore_errors=True)
    for k in range(N):
        ds = base(k, signed)
        if bits8:
            ds = eight_bit(ds)
        if syntax == ExplicitVRBigEndian:
            # OW values are written in the file's byte order.
            ds.PixelData = stored(k, signed).byteswap().tobytes()
        if syntax not in (ExplicitVRLittleEndian, DeflatedExplicitVRLittleEndian, ExplicitVRBigEndian):
            ds = compressed(ds, syntax, **kw)
        # File names unrelated to position.
        save(ds, d / f"IM{(k * 3 + 1) % N:02}.dcm", syntax)


def enhanced(path, syntax):
    order = [2, 0, 3, 1]
    ds = base(0)
    ds.SOPClassUID = ENHANCED_CT
    for tag in ("ImagePositionPatient", "ImageOrientationPatient", "PixelSpacing", "SliceThickness",
                "RescaleSlope", "RescaleIntercept", "InstanceNumber"):
        delattr(ds, tag)
    ds.NumberOfFrames = N
    shared = Dataset()
    pm = Dataset()
    pm.PixelSpacing = [0.75, 0.5]
    pm.SliceThickness = 2.5
    po = Dataset()
    po.ImageOrientationPatient = [1, 0, 0, 0, 1, 0]
    shared.PixelMeasuresSequence = Sequence([pm])
    shared.PlaneOrientationSequence = Sequence([po])
    ds.SharedFunctionalGroupsSequence = Sequence([shared])
    frames = []
    for k in order:
        f = Dataset()
        pp = Dataset()
        pp.ImagePositionPatient = [-20.0, -30.0, 10.0 + 2.5 * k]
        f.PlanePositionSequence = Sequence([pp])
        pv = Dataset()
        pv.RescaleSlope = 1
        pv.RescaleIntercept = -1024
        pv.RescaleType = "HU"
        f.PixelValueTransformationSequence = Sequence([pv])
        frames.append(f)
    ds.PerFrameFunctionalGroupsSequence = Sequence(frames)
    ds.PixelData = np.stack([stored(k) for k in order]).tobytes()
    if syntax != ExplicitVRLittleEndian:
        ds.compress(syntax)
    save(ds, path, syntax)


def main():
    series("plain")
    series("rle", RLELossless)
    series("jpegll", JPEGLosslessSV1)
    series("j2k", JPEG2000Lossless)
    series("deflate", DeflatedExplicitVRLittleEndian)
    series("jls", JPEGLSLossless)
    series("jpegll57", JPEGLossless)
    series("bigendian", ExplicitVRBigEndian)
    series("j2k_lossy", JPEG2000, j2k_cr=[8])
    series("plain8", bits8=True)
    series("jpeg8", JPEGBaseline8Bit, bits8=True)
    series("signed_plain", signed=True)
    series("signed_rle", RLELossless, signed=True)
    enhanced(HERE / "enhanced_plain.dcm", ExplicitVRLittleEndian)
    enhanced(HERE / "enhanced_rle.dcm", RLELossless)
    d = HERE / "two_series"
    shutil.rmtree(d, ignore_errors=True)
    for s in ("1.2.826.0.1.3680043.8.498.24.7", "1.2.826.0.1.3680043.8.498.24.8"):
        for k in range(2):
            save(base(k, series=s), d / f"S{s[-1]}_{k}.dcm", ExplicitVRLittleEndian)

    # Bad inputs: a valid header with a broken compressed frame.
    rle = (HERE / "rle" / "IM01.dcm").read_bytes()
    (BAD / "volume-dicom-rle-truncated.dcm").write_bytes(rle[: len(rle) - 3000])
    ds = base(0)
    ds.PixelData = encapsulate([b"\xff\xd8\xff\xc3" + bytes(range(256)) * 4 + b"\xff\xd9"])
    ds["PixelData"].VR = "OB"
    ds["PixelData"].is_undefined_length = True
    save(ds, BAD / "volume-dicom-jpeg-lossless-garbage.dcm", JPEGLosslessSV1)
    ds = base(0)
    frame = bytearray(struct.pack("<16I", 1, 64, *([0] * 14))) + bytes(10)
    ds.PixelData = encapsulate([bytes(frame)])
    ds["PixelData"].VR = "OB"
    ds["PixelData"].is_undefined_length = True
    save(ds, BAD / "volume-dicom-rle-short-segment.dcm", RLELossless)
    j2k = (HERE / "j2k" / "IM01.dcm").read_bytes()
    # Cut inside the codestream, then patch nothing: the fragment claims more than is there.
    (BAD / "volume-dicom-j2k-truncated.dcm").write_bytes(j2k[: len(j2k) // 2])
    print("fixtures written under", HERE)


if __name__ == "__main__":
    main()

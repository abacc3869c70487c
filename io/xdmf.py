"""The XDMF sidecar that makes a series of particle files one time series in ParaView: a
Temporal collection of Polyvertex grids whose data live in the HDF5 files (XDMF 2, which
ParaView's and VTK's XDMF readers both open)."""
import os

# numpy dtype -> (XDMF NumberType, Precision)
_TYPES = {"float64": ("Float", 8), "float32": ("Float", 4), "int64": ("Int", 8),
          "int32": ("Int", 4), "int8": ("Char", 1), "uint8": ("UChar", 1)}


def _item(n, width, dtype, ref):
    kind, prec = _TYPES[str(dtype)]
    dims = f"{n} {width}" if width > 1 else f"{n}"
    return (f'<DataItem Dimensions="{dims}" NumberType="{kind}" Precision="{prec}" '
            f'Format="HDF">{ref}</DataItem>')


def document(frames):
    """The XDMF text for `frames`: dicts with time, file (relative to the XDMF), n (particles)
    and fields [(name, width, dtype)]; "x" is the geometry (width 3)."""
    out = ['<?xml version="1.0" ?>', '<!DOCTYPE Xdmf SYSTEM "Xdmf.dtd" []>', '<Xdmf Version="2.0">',
           " <Domain>", '  <Grid Name="particles" GridType="Collection" CollectionType="Temporal">']
    for fr in frames:
        n, f = fr["n"], fr["file"]
        out.append(f'   <Grid Name="step {fr["step"]}" GridType="Uniform">')
        out.append(f'    <Time Value="{fr["time"]!r}"/>')
        out.append(f'    <Topology TopologyType="Polyvertex" NumberOfElements="{n}" NodesPerElement="1"/>')
        for name, width, dtype in fr["fields"]:
            ref = f"{f}:/{name}"
            if name == "x":
                out.append(f'    <Geometry GeometryType="XYZ">{_item(n, 3, dtype, ref)}</Geometry>')
                continue
            kind = "Vector" if width == 3 else "Scalar"
            out.append(f'    <Attribute Name="{name}" AttributeType="{kind}" Center="Node">'
                       f'{_item(n, width, dtype, ref)}</Attribute>')
        out.append("   </Grid>")
    out += ["  </Grid>", " </Domain>", "</Xdmf>", ""]
    return "\n".join(out)


def write(path, frames):
    """Write atomically (temporary name, then rename): a reader never sees half a file.  No
    fsync: it would wait for all the writeback of the node at every output, and the index can
    be rebuilt from the field files."""
    tmp = f"{path}.tmp{os.getpid()}"
    with open(tmp, "w") as fh:
        fh.write(document(frames))
    os.replace(tmp, path)

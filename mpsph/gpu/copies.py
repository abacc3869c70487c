"""The device copies a CUDA backend holds of host arrays, and which of them the device wrote last.

A copy is kept under a Key: a particle field under ("P", name), whichever bundle holds it (the
stages' rates are the particles' own); a neighbour list's array under ("L", name); the other
bundles' arrays under their bundle's tag; a stage's item list under ("items", "fluid" or
"walls"); a constant of a rebuild (a box's bounds, the partition's owner map) under ("const", the
id of its host array).  A host array that is a new one gets a new copy: the host writes no array
in place between rebuilds, and a rebuild replaces them all.
"""
from typing import NamedTuple

from mpsph.core.particles import FIELDS, RATES


class Key(NamedTuple):
    bundle: str        # "P", "L", "O", "U", "items", "const"
    name: object       # the field's name; a constant's host array's id


def key_of(tag, field):
    """Where the array `field` of the bundle tagged `tag` is kept (see the module's docstring)."""
    shared = tag == "P" or (tag == "O" and field in RATES) or (tag == "U" and field in FIELDS)
    return Key("P", field) if shared else Key(tag, field)


# the number density's within-support lists, which the stages alone read: as long as the pair list,
# rewritten at every evaluation, and no host code reads them (the host's measures read start and
# nbr), so a sync leaves them on the device
DEVICE_ONLY = frozenset({Key("L", "near"), Key("L", "n_near")})


class DeviceCopies:
    """Device copies by Key, through the transfers of `cs` (mpsph.gpu.stages)."""

    def __init__(self, cs):
        self.cs = cs
        self.held = {}       # Key -> (the host array, its device copy)
        self.newer = set()   # the keys whose device copy was written since the host's
        self.made = {}       # id of a host array -> (it, the device array made for it), until `of` takes it
        self.used = set()    # the constants a rebuild used
        self.models = {}     # id of a restricted Model the solver holds -> (it, its device copy)
        self.scratch = {}    # the halo exchanges' buffers, made once a rebuild (DeviceRows)

    def of(self, key, a):
        """The device copy of host array `a` under `key` (a new one for a new host array: the one
        made for it on the device, else a copy)."""
        if self.held.get(key, (None,))[0] is not a:
            made = self.made.pop(id(a), (None, None))
            self.held[key] = a, made[1] if made[0] is a else self.cs.to_device(a)
            self.newer.discard(key)
        return self.held[key][1]

    def bundle(self, tag, bundle):
        """The bundle with the device copies of its arrays."""
        return type(bundle)(*(self.of(key_of(tag, field), a) if hasattr(a, "shape") else a
                              for field, a in zip(bundle._fields, bundle)))

    def model(self, M):
        """The device copy of a model's tables (one per restricted Model the solver holds)."""
        if id(M) not in self.models:
            self.models[id(M)] = (M, self.cs.device_bundle(M))
        return self.models[id(M)][1]

    def constant(self, a):
        """The device copy of a host array that does not change in a rebuild, made once."""
        key = Key("const", id(a))
        self.used.add(key)
        return self.of(key, a)

    def made_for(self, host, dev):
        """`dev`, made on the device, is the copy of the new host array `host` (taken by `of`)."""
        self.made[id(host)] = host, dev

    def put(self, key, host, dev, newer=True):
        """`dev` is the copy under `key` of the host array `host` (newer than it, or not yet
        written)."""
        self.held[key] = host, dev
        if newer:
            self.newer.add(key)

    def wrote(self, keys):
        """The device wrote the copies under `keys`."""
        self.newer.update(keys)

    def download(self, keys):
        """The host's arrays of `keys` current, where the device wrote them since."""
        for key in sorted(self.newer & set(keys)):
            host, dev = self.held[key]
            self.cs.download(dev, host)
            self.newer.discard(key)

    def to_host(self, everything=False):
        """Every host array the device wrote current (but the within-support lists, DEVICE_ONLY,
        unless `everything`)."""
        self.download(self.newer - (set() if everything else DEVICE_ONLY))

    def rebuilding(self):
        """A rebuild starts: the neighbour lists freed (the rows move); what was made for the
        host's arrays of the last one and not taken dropped, and the constants it did not use (an
        old partition's)."""
        for key in [k for k in self.held if k.bundle == "L" or (k.bundle == "const" and k not in self.used)]:
            del self.held[key]
        self.newer = {key for key in self.newer if key.bundle != "L"}
        self.made.clear()
        self.scratch = {}
        self.used = set()

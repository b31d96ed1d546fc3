"""A small pure-Python ELF reader: what ``readelf -S -d -V`` shows of a shared library.

Enough for the portability test: section names, DT_NEEDED / DT_RPATH / DT_RUNPATH, the version
requirements of ``.gnu.version_r`` (which library and which symbol version, e.g. ``libc.so.6``
``GLIBC_2.14``), and which undefined dynamic symbol needs which version (``.dynsym`` with
``.gnu.version``). Both ELF classes and byte orders are read; nothing is executed.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass, field

SHT_DYNSYM = 11
SHT_DYNAMIC = 6
SHT_GNU_VERNEED = 0x6FFFFFFE
SHT_GNU_VERSYM = 0x6FFFFFFF
DT_NULL, DT_NEEDED, DT_RPATH, DT_RUNPATH = 0, 1, 15, 29


@dataclass
class Section:
    name: str
    type: int
    offset: int
    size: int
    link: int
    entsize: int


@dataclass
class ElfInfo:
    """What the portability test needs to know of one ELF file."""

    sections: list[Section]
    needed: list[str] = field(default_factory=list)
    rpaths: list[str] = field(default_factory=list)
    #: (library, version name), one per entry of .gnu.version_r
    version_needs: list[tuple[str, str]] = field(default_factory=list)
    #: undefined dynamic symbol -> version name it binds to (only versioned ones)
    symbol_versions: dict[str, str] = field(default_factory=dict)

    @property
    def section_names(self) -> list[str]:
        return [s.name for s in self.sections]


class ElfError(ValueError):
    pass


def _cstr(data: bytes, offset: int) -> str:
    end = data.index(b"\0", offset)
    return data[offset:end].decode("utf-8", "replace")


def read_elf(data: bytes) -> ElfInfo:
    """Parse the section headers and the dynamic, version and symbol tables of ``data``."""
    if data[:4] != b"\x7fELF":
        raise ElfError("not an ELF file")
    is64 = {1: False, 2: True}.get(data[4])
    order = {1: "<", 2: ">"}.get(data[5])
    if is64 is None or order is None:
        raise ElfError(f"unknown ELF class {data[4]} or data encoding {data[5]}")
    if is64:
        shoff, = struct.unpack_from(order + "Q", data, 0x28)
        shentsize, shnum, shstrndx = struct.unpack_from(order + "HHH", data, 0x3A)
        sh_fmt = order + "IIQQQQIIQQ"
    else:
        shoff, = struct.unpack_from(order + "I", data, 0x20)
        shentsize, shnum, shstrndx = struct.unpack_from(order + "HHH", data, 0x2E)
        sh_fmt = order + "IIIIIIIIII"
    raw = []
    for i in range(shnum):
        (name, typ, _flags, _addr, offset, size, link, _info, _align,
         entsize) = struct.unpack_from(sh_fmt, data, shoff + i * shentsize)
        raw.append((name, typ, offset, size, link, entsize))
    strtab_off = raw[shstrndx][2] if shnum else 0
    sections = [Section(_cstr(data, strtab_off + n), t, o, s, lk, es)
                for n, t, o, s, lk, es in raw]
    info = ElfInfo(sections=sections)

    def strtab(index: int) -> int:
        return sections[index].offset

    for sec in sections:
        if sec.type == SHT_DYNAMIC:
            fmt = order + ("qQ" if is64 else "iI")
            step = struct.calcsize(fmt)
            strings = strtab(sec.link)
            for off in range(sec.offset, sec.offset + sec.size, step):
                tag, val = struct.unpack_from(fmt, data, off)
                if tag == DT_NULL:
                    break
                if tag == DT_NEEDED:
                    info.needed.append(_cstr(data, strings + val))
                elif tag in (DT_RPATH, DT_RUNPATH):
                    info.rpaths.append(_cstr(data, strings + val))

    # .gnu.version_r: Elf_Verneed {vn_version u16, vn_cnt u16, vn_file u32, vn_aux u32,
    # vn_next u32} followed by Elf_Vernaux {vna_hash u32, vna_flags u16, vna_other u16,
    # vna_name u32, vna_next u32}; the same layout in both classes.
    index_to_version: dict[int, str] = {}
    for sec in sections:
        if sec.type != SHT_GNU_VERNEED:
            continue
        strings = strtab(sec.link)
        off = sec.offset
        while True:
            _ver, cnt, file_, aux, nxt = struct.unpack_from(order + "HHIII", data, off)
            library = _cstr(data, strings + file_)
            aux_off = off + aux
            for _ in range(cnt):
                _hash, _flags, other, name, aux_next = struct.unpack_from(
                    order + "IHHII", data, aux_off)
                version = _cstr(data, strings + name)
                info.version_needs.append((library, version))
                index_to_version[other] = version
                aux_off += aux_next
            if nxt == 0:
                break
            off += nxt

    versym = next((s for s in sections if s.type == SHT_GNU_VERSYM), None)
    dynsym = next((s for s in sections if s.type == SHT_DYNSYM), None)
    if versym is not None and dynsym is not None:
        strings = strtab(dynsym.link)
        sym_fmt = order + ("IBBHQQ" if is64 else "IIIBBH")
        count = dynsym.size // dynsym.entsize
        for i in range(count):
            fields = struct.unpack_from(sym_fmt, data, dynsym.offset + i * dynsym.entsize)
            name, shndx = fields[0], (fields[3] if is64 else fields[5])
            ver, = struct.unpack_from(order + "H", data, versym.offset + 2 * i)
            ver &= 0x7FFF  # bit 15: hidden
            if shndx == 0 and ver in index_to_version:  # SHN_UNDEF: imported
                info.symbol_versions[_cstr(data, strings + name)] = index_to_version[ver]
    return info

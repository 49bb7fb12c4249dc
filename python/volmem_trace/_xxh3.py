"""XXH3-64 for the reader's checksums.

Uses the ``xxhash`` module when it is installed; otherwise calls ``XXH3_64bits`` from the system's
libxxhash (Debian package libxxhash0, which the C++ build links against anyway) through ctypes, so
the reader needs no package beyond Debian's python3-protobuf, python3-zstandard and python3-numpy.
"""
import ctypes
import ctypes.util

try:  # pragma: no cover - depends on the machine
    import xxhash as _xxhash

    def xxh3_64(data) -> int:
        return _xxhash.xxh3_64_intdigest(bytes(data))

except ImportError:
    _lib = None
    for _name in ("libxxhash.so.0", ctypes.util.find_library("xxhash")):
        if not _name:
            continue
        try:
            _lib = ctypes.CDLL(_name)
            break
        except OSError:
            continue
    if _lib is None:
        raise ImportError("volmem_trace needs XXH3: install libxxhash0 (Debian) or the xxhash module")
    _lib.XXH3_64bits.restype = ctypes.c_uint64
    _lib.XXH3_64bits.argtypes = [ctypes.c_void_p, ctypes.c_size_t]

    def xxh3_64(data) -> int:
        """XXH3-64 of a bytes-like object (bytes, bytearray, memoryview, contiguous numpy array)."""
        if isinstance(data, bytes):
            return int(_lib.XXH3_64bits(data, len(data)))
        mv = memoryview(data).cast("B")
        if mv.nbytes == 0:
            return int(_lib.XXH3_64bits(None, 0))
        if mv.readonly:
            buf = ctypes.c_char_p(mv.tobytes())  # bytes objects are immutable: pass their buffer
            return int(_lib.XXH3_64bits(buf, mv.nbytes))
        arr = (ctypes.c_char * mv.nbytes).from_buffer(mv)
        return int(_lib.XXH3_64bits(ctypes.addressof(arr), mv.nbytes))

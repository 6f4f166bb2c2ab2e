"""Small scene builders for the tests (dicts in the scene schema)."""


def box(name, material, size, pos, temperature_k, **kw):
    o = {"name": name, "material": material, "shape": {"type": "box", "size_m": list(size)},
         "pose": {"position_m": list(pos)}, "temperature_k": temperature_k}
    o.update(kw)
    return o


def scene(objects, **kw):
    s = {"name": "test", "objects": objects}
    s.update(kw)
    return s

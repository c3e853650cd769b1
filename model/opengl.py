"""The reference renderer: real OpenGL 1.x fixed-function lighting through Mesa's OSMesa.

`GLRenderer(width, height).render(scene, view, lighting)` draws `scene.mesh` with the GL state
that docs/opengl.md describes and returns the (H, W, 3) uint8 image, row 0 at the top. The mesh
is turned once into de-indexed client vertex arrays (positions, normals (N, 3) float64, in draw
order) plus a list of draw calls per run of one material and one object; each render only
loads lighting, materials and matrices and replays the draw calls, so re-rendering with changed
constants is cheap. A view's own lights are in `scene.lighting_for(view)`; a view's own object
transforms (model.perview) are GL's: the object's runs are drawn with the viewing matrix times
the transform (glMultMatrix) as the modelview, the mesh itself as the scene file places it.

With `scene.framebuffer_srgb` it draws into a framebuffer object whose color renderbuffer is
GL_SRGB8_ALPHA8 (and whose depth renderbuffer is GL_DEPTH_COMPONENT24, as OSMesa's own
buffer) with GL_FRAMEBUFFER_SRGB enabled, cleared and drawn the same way, and reads the stored
(encoded) values back with glReadPixels. It needs GL 3.0 or ARB_framebuffer_object with
ARB_framebuffer_sRGB; Mesa's OSMesa compatibility context has both. OSMesa's own buffer is
not sRGB-capable: the enable alone would change nothing there.

Primitives: consecutive triangles of one `mesh.face` with `provoking == 0` are one GL_POLYGON
(vertices t[first][0], t[first][1], then t[k][2] for each of its triangles: the fan GL draws);
a triangle with `provoking == 2` is a GL_TRIANGLES triangle with its corners in stored order.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np

from .perview import object_of_vertex
from .state import MAX_LIGHTS, Lighting, Material, validate

_GL = None  # (OpenGL.GL, OpenGL.osmesa, OpenGL.arrays) once imported


def gl():
    """Import PyOpenGL on the OSMesa platform (once); RuntimeError when that is impossible."""
    global _GL
    if _GL is None:
        os.environ.setdefault("PYOPENGL_PLATFORM", "osmesa")
        try:
            from OpenGL import GL, arrays, osmesa
            osmesa.OSMesaCreateContextExt  # noqa: B018 - fails when libOSMesa is missing
        except Exception as exc:  # ImportError, or PyOpenGL's own platform errors
            raise RuntimeError("OpenGL reference renderer unavailable (PYOPENGL_PLATFORM="
                               f"{os.environ.get('PYOPENGL_PLATFORM')!r}): {exc}; "
                               "install libosmesa6 and PyOpenGL") from exc
        _GL = (GL, osmesa, arrays)
    return _GL


def _f32(x) -> np.ndarray:
    return np.ascontiguousarray(np.asarray(x, np.float32))


@dataclass(frozen=True)
class _Geometry:
    """A mesh ready to draw. positions, normals (N, 3) float64 in draw order; runs: one
    (material index, object index, calls) per run of consecutive primitives of one material
    and one object, calls a list of (mode, firsts (P,) int32, counts (P,) int32) drawn in
    order."""

    positions: np.ndarray
    normals: np.ndarray
    runs: tuple


def _build_geometry(mesh, GL, offsets: tuple[int, ...] = ()) -> _Geometry:
    """offsets: where each object's vertices start in the mesh (Scene.object_vertices); ()
    for one object."""
    tri = np.asarray(mesh.triangles, np.int64).reshape(-1, 3)
    t = len(tri)
    poly = np.asarray(mesh.provoking).reshape(-1) == 0
    face = np.asarray(mesh.face).reshape(-1)
    mat = np.asarray(mesh.material)[tri[:, 0]] if t else np.zeros(0, np.int64)
    obj = object_of_vertex(offsets, tri[:, 0]) if offsets else np.zeros(t, np.int64)
    # A triangle starts a primitive unless it continues the polygon of the triangle before it.
    cont = np.zeros(t, bool)
    if t > 1:
        cont[1:] = (poly[1:] & poly[:-1] & (face[1:] == face[:-1]) & (mat[1:] == mat[:-1])
                    & (obj[1:] == obj[:-1]))
    start = ~cont
    emit = np.ones((t, 3), bool)
    emit[cont, :2] = False                      # a continuing fan triangle adds only t[k][2]
    order = tri[emit]                           # vertex indices in draw order
    per_tri = emit.sum(axis=1)
    vstart = np.concatenate([[0], np.cumsum(per_tri)])
    prim_tri = np.flatnonzero(start)            # first triangle of each primitive
    firsts = vstart[prim_tri]
    counts = np.diff(np.append(firsts, len(order)))
    kind = poly[prim_tri]                       # True: GL_POLYGON, False: GL_TRIANGLES
    pmat, pobj = mat[prim_tri], obj[prim_tri]
    runs = []
    p = 0
    while p < len(prim_tri):                    # split into material runs, then draw calls
        q = p
        while q < len(prim_tri) and pmat[q] == pmat[p] and pobj[q] == pobj[p]:
            q += 1
        calls, a = [], p
        while a < q:
            b = a
            while b < q and kind[b] == kind[a]:
                b += 1
            if kind[a]:
                calls.append((GL.GL_POLYGON, firsts[a:b].astype(np.int32),
                              counts[a:b].astype(np.int32)))
            else:
                calls.append((GL.GL_TRIANGLES, firsts[a:a + 1].astype(np.int32),
                              np.array([counts[a:b].sum()], np.int32)))
            a = b
        runs.append((int(pmat[p]), int(pobj[p]), tuple(calls)))
        p = q
    pos = np.ascontiguousarray(np.asarray(mesh.positions, np.float64)[order])
    nrm = np.ascontiguousarray(np.asarray(mesh.normals, np.float64)[order])
    return _Geometry(pos.reshape(-1, 3), nrm.reshape(-1, 3), tuple(runs))


class GLRenderer:
    """One OSMesa RGBA context (24-bit depth) and its (height, width, 4) uint8 color buffer,
    created on the first render, and an sRGB framebuffer object of the same size, created on
    the first render of a `framebuffer_srgb` scene. Geometry is cached for the last
    `scene.mesh` object drawn."""

    def __init__(self, width: int, height: int):
        self.width, self.height = int(width), int(height)
        self._ctx = None
        self._buf = None
        self._fbo = None
        self._mesh = None
        self._offsets: tuple[int, ...] = ()
        self._geom: _Geometry | None = None

    def _make_current(self):
        GL, osmesa, arrays = gl()
        if self._ctx is None:
            try:
                ctx = osmesa.OSMesaCreateContextExt(osmesa.OSMESA_RGBA, 24, 0, 0, None)
            except Exception as exc:
                raise RuntimeError(f"OSMesa context creation failed: {exc}; "
                                   "install libosmesa6 and PyOpenGL") from exc
            if not ctx:
                raise RuntimeError("OSMesaCreateContextExt returned no context; "
                                   "install libosmesa6 and PyOpenGL")
            self._ctx = ctx
            self._buf = arrays.GLubyteArray.zeros((self.height, self.width, 4))
        if not osmesa.OSMesaMakeCurrent(self._ctx, self._buf, GL.GL_UNSIGNED_BYTE,
                                        self.width, self.height):
            raise RuntimeError(f"OSMesaMakeCurrent failed for {self.width}x{self.height}")
        return GL

    def close(self) -> None:
        """Destroy the context (a later render creates a new one)."""
        if self._ctx is not None and _GL is not None:
            _GL[1].OSMesaDestroyContext(self._ctx)
        self._ctx = self._buf = self._fbo = self._mesh = self._geom = None

    def __del__(self):
        try:
            self.close()
        except Exception:
            pass

    def _srgb_framebuffer(self, GL) -> int:
        """The framebuffer object with a GL_SRGB8_ALPHA8 color and a 24-bit depth renderbuffer
        (created once); RuntimeError where this OpenGL cannot make one."""
        if self._fbo is not None:
            return self._fbo
        try:
            fbo = GL.glGenFramebuffers(1)
            GL.glBindFramebuffer(GL.GL_FRAMEBUFFER, fbo)
            color, depth = GL.glGenRenderbuffers(2)
            for rb, fmt, attachment in ((color, GL.GL_SRGB8_ALPHA8, GL.GL_COLOR_ATTACHMENT0),
                                        (depth, GL.GL_DEPTH_COMPONENT24, GL.GL_DEPTH_ATTACHMENT)):
                GL.glBindRenderbuffer(GL.GL_RENDERBUFFER, rb)
                GL.glRenderbufferStorage(GL.GL_RENDERBUFFER, fmt, self.width, self.height)
                GL.glFramebufferRenderbuffer(GL.GL_FRAMEBUFFER, attachment, GL.GL_RENDERBUFFER, rb)
            complete = GL.glCheckFramebufferStatus(GL.GL_FRAMEBUFFER) == GL.GL_FRAMEBUFFER_COMPLETE
            encoding = GL.glGetFramebufferAttachmentParameteriv(
                GL.GL_FRAMEBUFFER, GL.GL_COLOR_ATTACHMENT0,
                GL.GL_FRAMEBUFFER_ATTACHMENT_COLOR_ENCODING)
        except Exception as exc:  # PyOpenGL's NullFunctionError, GLError
            raise RuntimeError("framebuffer_srgb: this OpenGL cannot make an sRGB framebuffer "
                               f"object (GL 3.0 or ARB_framebuffer_object and "
                               f"ARB_framebuffer_sRGB are needed): {exc}") from exc
        if not complete or int(encoding) != GL.GL_SRGB:
            raise RuntimeError("framebuffer_srgb: the GL_SRGB8_ALPHA8 framebuffer object is "
                               f"{'not complete' if not complete else 'not sRGB-encoded'}")
        self._fbo = fbo
        return fbo

    def _bind_target(self, GL, srgb: bool) -> None:
        """Draw into the sRGB framebuffer object with GL_FRAMEBUFFER_SRGB on, or into OSMesa's
        own buffer (the enable off, where it was ever turned on)."""
        if srgb:
            GL.glBindFramebuffer(GL.GL_FRAMEBUFFER, self._srgb_framebuffer(GL))
            GL.glEnable(GL.GL_FRAMEBUFFER_SRGB)
        elif self._fbo is not None:
            GL.glBindFramebuffer(GL.GL_FRAMEBUFFER, 0)
            GL.glDisable(GL.GL_FRAMEBUFFER_SRGB)

    def _read_back(self, GL, srgb: bool) -> np.ndarray:
        """(height, width, 3) uint8 of what was drawn, row 0 at the top: the sRGB object's
        stored values, read with the enable off (a plain copy of the stored bytes), or
        OSMesa's buffer."""
        if not srgb:
            return np.array(np.asarray(self._buf)[::-1, :, :3], dtype=np.uint8)
        GL.glDisable(GL.GL_FRAMEBUFFER_SRGB)
        GL.glPixelStorei(GL.GL_PACK_ALIGNMENT, 1)
        raw = GL.glReadPixels(0, 0, self.width, self.height, GL.GL_RGBA, GL.GL_UNSIGNED_BYTE)
        img = np.frombuffer(raw, np.uint8).reshape(self.height, self.width, 4)
        return np.array(img[::-1, :, :3])

    @staticmethod
    def _set_lights(GL, lighting: Lighting, modelview: np.ndarray) -> None:
        lm = lighting.light_model
        GL.glLightModelfv(GL.GL_LIGHT_MODEL_AMBIENT, _f32(lm.ambient))
        GL.glLightModeli(GL.GL_LIGHT_MODEL_LOCAL_VIEWER, int(bool(lm.local_viewer)))
        GL.glLightModeli(GL.GL_LIGHT_MODEL_TWO_SIDE, int(bool(lm.two_side)))
        for i in range(MAX_LIGHTS):
            li = GL.GL_LIGHT0 + i
            if i >= len(lighting.lights) or not lighting.lights[i].enabled:
                GL.glDisable(li)
                if i >= len(lighting.lights):
                    continue
            else:
                GL.glEnable(li)
            light = lighting.lights[i]
            for key, pname in (("ambient", GL.GL_AMBIENT), ("diffuse", GL.GL_DIFFUSE),
                               ("specular", GL.GL_SPECULAR)):
                GL.glLightfv(li, pname, _f32(getattr(light, key)))
            for key, pname in (("spot_exponent", GL.GL_SPOT_EXPONENT),
                               ("spot_cutoff", GL.GL_SPOT_CUTOFF),
                               ("constant_attenuation", GL.GL_CONSTANT_ATTENUATION),
                               ("linear_attenuation", GL.GL_LINEAR_ATTENUATION),
                               ("quadratic_attenuation", GL.GL_QUADRATIC_ATTENUATION)):
                GL.glLightf(li, pname, float(np.asarray(getattr(light, key), np.float32)))
            GL.glMatrixMode(GL.GL_MODELVIEW)
            GL.glLoadMatrixd(modelview if light.frame == "world" else np.eye(4))
            GL.glLightfv(li, GL.GL_POSITION, _f32(light.position))
            GL.glLightfv(li, GL.GL_SPOT_DIRECTION, _f32(light.spot_direction))

    @staticmethod
    def _set_material(GL, m: Material) -> None:
        for side, mm in ((GL.GL_FRONT, m), (GL.GL_BACK, m.back_or_front)):
            for key, pname in (("ambient", GL.GL_AMBIENT), ("diffuse", GL.GL_DIFFUSE),
                               ("specular", GL.GL_SPECULAR), ("emission", GL.GL_EMISSION)):
                GL.glMaterialfv(side, pname, _f32(getattr(mm, key)))
            GL.glMaterialf(side, GL.GL_SHININESS, float(np.asarray(mm.shininess, np.float32)))

    def render(self, scene, view: int = 0, lighting: Lighting | None = None) -> np.ndarray:
        """Draw `scene` as seen by `scene.views[view].camera`, lit by `lighting` (default
        `scene.lighting_for(view)`). Returns (height, width, 3) uint8 RGB, row 0 at the top."""
        if (scene.width, scene.height) != (self.width, self.height):
            raise ValueError(f"scene is {scene.width}x{scene.height}, renderer is "
                             f"{self.width}x{self.height}")
        if scene.shade_model not in ("smooth", "flat"):
            raise ValueError(f"shade_model = {scene.shade_model!r}: OpenGL 1.x draws 'smooth' or "
                             "'flat'; 'phong' (per-pixel lighting) exists only in the model")
        lighting = scene.lighting_for(view) if lighting is None else lighting
        validate(lighting)
        mesh = scene.mesh
        names = tuple(mesh.material_names) or tuple(lighting.materials)
        missing = sorted({names[i] for i in np.unique(mesh.material)} - set(lighting.materials))
        if missing:
            raise ValueError(f"material(s) {missing} used by the mesh are not in the lighting; "
                             f"defined: {list(lighting.materials)}")
        cam = scene.views[view].camera
        proj = np.ascontiguousarray(np.asarray(cam.projection, np.float64).T)
        mv = np.ascontiguousarray(np.asarray(cam.modelview, np.float64).T)

        offsets = tuple(getattr(scene, "object_vertices", ()))
        moves = scene.views[view].objects

        GL = self._make_current()
        if self._mesh is not mesh or self._offsets != offsets:
            self._geom, self._mesh = _build_geometry(mesh, GL, offsets), mesh
            self._offsets = offsets
        geom = self._geom
        self._bind_target(GL, scene.framebuffer_srgb)
        GL.glViewport(0, 0, self.width, self.height)
        GL.glClearColor(*(float(c) for c in scene.background[:3]), 1.0)
        GL.glClearDepth(1.0)
        for cap, on in ((GL.GL_DEPTH_TEST, True), (GL.GL_LIGHTING, True),
                        (GL.GL_NORMALIZE, True), (GL.GL_CULL_FACE, False),
                        (GL.GL_DITHER, False), (GL.GL_COLOR_MATERIAL, False),
                        (GL.GL_BLEND, False)):
            (GL.glEnable if on else GL.glDisable)(cap)
        GL.glDepthFunc(GL.GL_LESS)
        GL.glShadeModel(GL.GL_FLAT if scene.shade_model == "flat" else GL.GL_SMOOTH)
        GL.glMatrixMode(GL.GL_PROJECTION)
        GL.glLoadMatrixd(proj)
        self._set_lights(GL, lighting, mv)
        GL.glMatrixMode(GL.GL_MODELVIEW)
        GL.glLoadMatrixd(mv)
        GL.glClear(GL.GL_COLOR_BUFFER_BIT | GL.GL_DEPTH_BUFFER_BIT)

        if geom.runs:
            GL.glEnableClientState(GL.GL_VERTEX_ARRAY)
            GL.glEnableClientState(GL.GL_NORMAL_ARRAY)
            GL.glVertexPointer(3, GL.GL_DOUBLE, 0, geom.positions)
            GL.glNormalPointer(GL.GL_DOUBLE, 0, geom.normals)
            moved = None                        # the object transform now on the modelview
            for mat_index, obj, calls in geom.runs:
                move = moves[obj] if obj < len(moves) else None
                if move is not moved:           # the viewing matrix, times the view's move
                    GL.glLoadMatrixd(mv)
                    if move is not None:
                        GL.glMultMatrixd(np.ascontiguousarray(np.asarray(move, np.float64).T))
                    moved = move
                self._set_material(GL, lighting.materials[names[mat_index]])
                for mode, firsts, counts in calls:
                    if len(firsts) == 1:
                        GL.glDrawArrays(mode, int(firsts[0]), int(counts[0]))
                    else:
                        GL.glMultiDrawArrays(mode, firsts, counts, len(firsts))
            GL.glDisableClientState(GL.GL_VERTEX_ARRAY)
            GL.glDisableClientState(GL.GL_NORMAL_ARRAY)
        GL.glFinish()
        return self._read_back(GL, scene.framebuffer_srgb)


_RENDERERS: dict[tuple[int, int], GLRenderer] = {}


def available() -> None:
    """Raise RuntimeError, saying why, when real OpenGL through OSMesa cannot be used."""
    gl()


def render_gl(scene, view: int = 0, lighting: Lighting | None = None) -> np.ndarray:
    """`GLRenderer.render` with one cached renderer per (width, height): (H, W, 3) uint8."""
    key = (int(scene.width), int(scene.height))
    if key not in _RENDERERS:
        _RENDERERS[key] = GLRenderer(*key)
    return _RENDERERS[key].render(scene, view, lighting)


def gl_strings() -> dict:
    """{"vendor", "renderer", "version"}: GL_VENDOR, GL_RENDERER and GL_VERSION of the OpenGL
    that `render_gl` draws with (what a record of GL renders names)."""
    key = next(iter(_RENDERERS), (1, 1))
    if key not in _RENDERERS:
        _RENDERERS[key] = GLRenderer(*key)
    GL = _RENDERERS[key]._make_current()
    return {name: GL.glGetString(getattr(GL, f"GL_{name.upper()}")).decode()
            for name in ("vendor", "renderer", "version")}

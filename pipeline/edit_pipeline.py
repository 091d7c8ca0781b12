"""``EditPipeline``: point cloud -> part hierarchy -> StructEdit edits -> edited point clouds.

Three components, each loaded on first use by ``from_pretrained`` (bundled weights, CPU, offline)
or passed in explicitly (tests pass tiny models):

- a segmenter: ``segment(points (N, 3), seed=0, yaw=None) -> result`` with ``result.shape`` (a ``Shape`` in
  the frame of the points it was given) and ``result.point_part`` (N,) (pre-order node of each
  point; -1 for points it leaves out); ``yaw``: the turn to segment at, None to search it;
- optionally a furniture segmenter: ``classify(points, seed=0) -> (category, yaw)`` (a root label:
  ``chair``, ``table``, ``storage_furniture``) and ``segment(points, seed=0, yaw=None, category=None)``
  likewise, and an editor per category (``editors``); a chair goes on to the chair segmenter and
  editor;
- an editor (``StructEdit``): ``encode_delta(sources, deltas) -> z (B, D)``,
  ``decode_delta(sources, z) -> list[ShapeDelta]`` and ``config.feature_size``;
- an image encoder (``ImageToStructure``, only for ``analogy``): ``predict(image) -> Shape``; a
  category may have its own (``image_encoders``), which reads the images of an analogy whose cloud
  is of that category.

The pipeline works on deltas, not edited shapes, so that every surviving source part knows the
edited part it became (``apply_delta_tracked``) and back-projection moves its points exactly.
After each delta a contact step (``structedit.contact.hold_contacts``; ``contact=False`` turns it
off) nudges the edited leaf boxes so that parts that touched still touch and added parts attach,
measured between the points each part has or will get (``leaf_samples``); an added part that
still touches nothing is dropped from the edit (``EditResult.contacts[i].dropped`` names it).
In a transfer, added parts may copy the parts of the example cloud B (``PartDonor``).
``generate`` decodes ``pool`` codes per edit and shows the plausible, varied ones
(``pipeline.proposals``).

Choices the paper leaves open: clouds are turned upright (``up``: the input's up axis; ``"auto"``
finds it, ``segmentation.upright``, with the furniture segmenter's upright model), normalised
to the unit sphere and turned about the up axis to face as the training shapes (the yaw the
furniture segmenter found when it told the category, else the one the chair segmenter finds,
``PartSegmenter.find_yaw``) before segmentation and editing (``Frame``); every
output is mapped back to the input frame. Degenerate clouds and clouds the recogniser does not
take for furniture (``segmentation.recogniser``) raise ``NotFurnitureError`` unless ``force``.
Meshes are sampled to ``mesh_points`` points (``segmentation.point_io``). Clouds larger than
``max_segment_points`` are segmented from a seeded random subset and the other points take the
part of the nearest segmented point (``segmentation.subset``; so the edit still moves every point);
points the segmenter leaves unlabelled are assigned the same way (to the part whose box surface is
nearest when it labels none).
"""
from __future__ import annotations

import numbers
import os
import warnings
from dataclasses import dataclass, field
from typing import Any, Callable, Sequence, Union

import numpy as np

from segmentation.floor import floor_mask
from segmentation.orientation import up_matrix
from segmentation.point_io import MESH_POINTS, CloudFormat, PointCloud, PointCloudError, check_points, read_cloud
from segmentation.recogniser import NotFurnitureError, check_furniture, check_structure
from segmentation.routing import CATEGORY_NAMES, segment_routed
from segmentation.subset import (MAX_SEGMENT_POINTS, canonical_subset, distinct_order, seeded_subset,
                                 spread_labels)
from segmentation.strays import stray_mask
from segmentation.upright import AUTO_UP, up_doubt
from structedit.delta import IDENTITY_BOX_DELTA, KEEP, ShapeDelta, compute_delta
from structedit.cli_util import check_seed
from structedit.errors import InputError
from structedit.shape import Shape

from .backproject import (EditSummary, PartDonor, apply_delta_tracked, backproject, leaf_samples, nearest_leaf,
                          point_spacing, surface_density)
from .frame import Frame
from .proposals import POOL, choose_from_pools

CloudInput = Union[str, os.PathLike, np.ndarray, PointCloud]
CONTACT_POINTS = 20_000  # the contact step finds where parts meet (anchors, samples) on at most this many points
# of a cloud (a seeded subset; its tolerance still from all of them): on all the points of a 1M-point scan the
# closest pairs took 48 s; at this density the closest points of touching parts are still well within
# ``structedit.contact.TOLERANCE``
MIN_POINTS = 256  # fewer points than this cannot be segmented into parts reliably
FLOOR_RESAMPLE_SHARE = 0.5  # a mesh whose floor takes more of its samples than this is sampled again, more densely,
MAX_MESH_RESAMPLE = 10  # ... with up to this many times its points, so that about as many lie on the shape itself
SEGMENT_PASSES = 1  # network passes of the segmenter here: the parts (instances, labels, boxes) come from the
# first pass alone and the others only refine the per-point semantic labels, which no edit uses, so on the
# README's 10k-point chair 1 and 3 passes give the same edits to the point, in 0.38 against 0.74 CPU s
# of segmentation (``structedit segment``, which writes those labels, keeps the segmenter's default)
DEFAULT_EDITOR = "real_chair_structedit_vae"  # better than the synthetic-world editor on real chairs (RESULTS.md)
FURNITURE_SEGMENTER = "furniture_segmenter"  # chairs, tables and storage furniture in PartNet's vocabulary
CATEGORY_EDITORS = {"table": "real_table_structedit_vae", "storage_furniture": "real_storage_structedit_vae"}
# these two decode with ``StructEdit.debias``: trained with the paper's box-delta weight, they get thin parts' sizes
# wrong the same way for every code (the table editor thickens stretchers 4x); the chair editor, trained with 10x
# that weight, has no such bias to take out (``benchmarks/part_proportions.py``, RESULTS.md)
DEBIASED_EDITORS = frozenset(CATEGORY_EDITORS)
# the image encoder of each category, trained on renders of its real structures; their StructureNets
# speak the vocabulary of the category's editor (the general one, ``image_encoder``, knows the
# synthetic chairs, sofas and stools and reads real chairs far worse: RESULTS.md)
CATEGORY_IMAGE_ENCODERS = {"chair": "chair_image_encoder", "table": "table_image_encoder",
                           "storage_furniture": "storage_image_encoder"}


@dataclass
class SegmentedCloud:
    """A cloud and its parts. cloud: as given (input frame); frame: its upright unit-sphere frame;
    shape: the part hierarchy in the unit frame; point_part: (N,) pre-order node of every point;
    subsampled: whether segmentation saw only a subsample; yaw_scores: the segmenter's score of
    each candidate yaw (empty if it searched none); recognition: the recogniser's scores over their
    thresholds (``FurnitureRecogniser.scores``; None without a recogniser); up_scores: {axis: score}
    of the upright model when the up axis was found (``up="auto"``) or checked (``check_up``), else None;
    up_doubt: why the named up axis looks wrong (``segmentation.upright.up_doubt``), else None; floor_points: how many
    points of a floor under the shape were left out of ``cloud`` (``segmentation.floor``); stray_points: how many
    stray points (outliers, ``segmentation.strays``); kept: (len(cloud),) the indices of ``cloud``'s points in the
    cloud as read (a mesh: as sampled)."""

    cloud: PointCloud
    frame: Frame
    shape: Shape
    point_part: np.ndarray
    subsampled: bool = False
    yaw_scores: np.ndarray = field(default_factory=lambda: np.zeros(0))
    recognition: dict[str, float] | None = None
    up_scores: dict[str, float] | None = None
    floor_points: int = 0
    up_doubt: str | None = None
    stray_points: int = 0
    kept: np.ndarray | None = None


@dataclass
class EditResult:
    """The edits of one cloud.

    clouds : edited clouds in the input's frame and format, with the per-point properties
        ``part`` (pre-order node of ``shapes[i]``) and ``is_new`` (1 = a new point, not an input point);
    source_shape : the segmented part hierarchy (unit-sphere frame, ``frame.shape_from_unit`` maps it);
    shapes : the edited hierarchies (unit-sphere frame); deltas : source_shape -> shapes[i];
    summaries : what each edit did; source : the segmented input; contacts : what the contact
    step did to each edit (empty when it is off); examples : the example pair A, B of a transfer
    (``SegmentedCloud``s) or of an analogy (``Shape``s, unit frame), else None; set_aside : per
    generated edit, why ``pipeline.proposals`` would set it aside (None: it passes; a reason: shown
    because too few passed), empty for a transfer or an analogy.
    """

    clouds: list[PointCloud]
    source_shape: Shape
    shapes: list[Shape]
    summaries: list[EditSummary]
    deltas: list[ShapeDelta] = field(default_factory=list)
    source: SegmentedCloud | None = None
    contacts: list = field(default_factory=list)
    examples: tuple | None = None
    set_aside: list = field(default_factory=list)

    @property
    def frame(self) -> Frame:
        return self.source.frame


def check_edit_count(n) -> None:
    """InputError unless ``n`` (edits asked for from Python) is a whole number of at least 1."""
    if isinstance(n, bool) or not isinstance(n, numbers.Integral) or n < 1:
        raise InputError(f"the number of edits must be a whole number of at least 1, got {n!r}")


class EditPipeline:
    """Structure-aware edits of point clouds (see the module docstring)."""

    def __init__(self, segmenter: Any = None, editor: Any = None, image_encoder: Any = None, *,
                 recogniser: Any = None, furniture_segmenter: Any = None, furniture_recogniser: Any = None,
                 editors: dict[str, Any] | None = None, image_encoders: dict[str, Any] | None = None,
                 up: str = "y", force: bool = False,
                 mesh_points: int = MESH_POINTS, max_segment_points: int = MAX_SEGMENT_POINTS,
                 min_points: int = MIN_POINTS, loaders: dict[str, Callable[[], Any]] | None = None,
                 contact: bool = True, category: str | None = None, pool: int = POOL, keep_floor: bool = False,
                 check_up: bool = False):
        self._components = {"segmenter": segmenter, "editor": editor, "image_encoder": image_encoder,
                            "recogniser": recogniser, "furniture_segmenter": furniture_segmenter,
                            "furniture_recogniser": furniture_recogniser,
                            **{f"editor:{c}": e for c, e in (editors or {}).items()},
                            **{f"image_encoder:{c}": e for c, e in (image_encoders or {}).items()}}
        self._loaders = dict(loaders or {})
        self.up = up
        self.force = force
        self.mesh_points = mesh_points
        self.max_segment_points = max_segment_points
        self.min_points = min_points
        self.contact = contact
        self.keep_floor = keep_floor  # False: a floor under the shape is left out (``segmentation.floor``)
        self.check_up = check_up  # True: a named up axis is checked by the upright model (``segment``)
        if isinstance(pool, bool) or not isinstance(pool, numbers.Integral) or pool < 1:
            raise InputError(f"the proposal pool is a whole number of at least 1 code per edit, got {pool!r}")
        self.pool = pool  # codes decoded per edit that generate shows (pipeline.proposals)
        self.category = CATEGORY_NAMES.get(category, category)  # None: found by the furniture segmenter; else a
        # root label it must take
        self.device = "cpu"

    @classmethod
    def from_pretrained(cls, segmenter: str | None = None, editor: str = DEFAULT_EDITOR,
                        image_encoder: str | None = None, furniture_segmenter: str | None = FURNITURE_SEGMENTER,
                        editors: dict[str, str] | None = None, **options) -> "EditPipeline":
        """The bundled models (names or checkpoint paths; None = each package's default), each
        loaded when first needed. The editor of chairs defaults to the StructEdit trained on real
        PartNet chairs (``DEFAULT_EDITOR``; ``editor="structedit_vae"`` is the synthetic-world one);
        tables and storage furniture get theirs (``CATEGORY_EDITORS``; ``editors`` {category: name or
        path} replaces some). Each category gets its image encoder (``CATEGORY_IMAGE_ENCODERS``)
        unless ``image_encoder`` names one for all. ``furniture_segmenter`` None: every cloud is
        taken for a chair, as before it existed. The bundled editors of ``DEBIASED_EDITORS`` decode
        with ``StructEdit.debias`` on (their bias was measured; another editor's was not). A segmenter or
        editor name that is no bundled name or file is a FileNotFoundError here, before any cloud is read."""
        unknown = sorted(set(editors or {}) - set(CATEGORY_EDITORS))
        if unknown:
            raise InputError(f"no editor category {', '.join(unknown)}: use {', '.join(CATEGORY_EDITORS)} "
                             "(chairs: editor=)")
        category_editors = {**CATEGORY_EDITORS, **(editors or {})}
        from segmentation.segmenter import resolve_weights
        from structedit.pretrained import resolve_checkpoint

        for weights in (segmenter, furniture_segmenter):  # a name or path that is no file fails now, not after a
            if weights is not None:                        # cloud was read and segmented
                resolve_weights(weights)
        for weights in (editor, *(category_editors.values() if furniture_segmenter is not None else ())):
            resolve_checkpoint(weights, what="editor weights")

        def segmenter_loader(weights: str | None):
            def load():
                from segmentation import PartSegmenter

                model = PartSegmenter.from_pretrained(weights)
                model.passes = SEGMENT_PASSES
                return model
            return load

        def recogniser_loader(weights: str | None):
            def load():
                from segmentation.recogniser import recogniser_for

                return recogniser_for(weights)
            return load

        def upright_loader(weights: str):
            def load():
                from segmentation.upright import upright_model_for

                return upright_model_for(weights)
            return load

        def editor_loader(weights: str, debias: bool = False):
            def load():
                from structedit.model_structedit import StructEdit

                model = StructEdit.from_pretrained(weights)
                model.debias = debias
                return model
            return load

        def image_encoder_loader(weights: str | None):
            def load():
                from imaging.image_to_structure import ImageToStructure

                return ImageToStructure.from_pretrained(weights)
            return load

        loaders = {"segmenter": segmenter_loader(segmenter), "editor": editor_loader(editor),
                   "image_encoder": image_encoder_loader(image_encoder), "recogniser": recogniser_loader(segmenter)}
        if furniture_segmenter is not None:
            loaders.update({"furniture_segmenter": segmenter_loader(furniture_segmenter),
                            "furniture_recogniser": recogniser_loader(furniture_segmenter),
                            "upright": upright_loader(furniture_segmenter),
                            **{f"editor:{c}": editor_loader(w, c in DEBIASED_EDITORS and w == CATEGORY_EDITORS[c])
                               for c, w in category_editors.items()}})
        if image_encoder is None:
            loaders.update({f"image_encoder:{c}": image_encoder_loader(w) for c, w in CATEGORY_IMAGE_ENCODERS.items()})
        return cls(loaders=loaders, **options)

    def to(self, device) -> "EditPipeline":
        """Run the models on ``device`` (those loaded now and those loaded later); returns self.
        InputError, before anything moves, for a device torch does not know or this machine lacks."""
        from structedit.cli_util import resolve_device

        device = resolve_device(device, "device")
        for component in self._components.values():
            if hasattr(component, "to"):
                component.to(device)
        self.device = device
        return self

    # ---------------------------------------------------------------------------- components

    def component(self, name: str) -> Any:
        """The segmenter, editor or image encoder, loaded on first use."""
        if self._components.get(name) is None:
            if name not in self._loaders:
                raise ValueError(f"this pipeline has no {name.replace('_', ' ')}: pass one or use from_pretrained()")
            component = self._loaders.pop(name)()  # a loader runs once, even if it gives None
            self._components[name] = component.to(self.device) if hasattr(component, "to") else component
        return self._components[name]

    def has(self, name: str) -> bool:
        """Whether this pipeline has the component ``name`` (given, or with a loader)."""
        return self._components.get(name) is not None or name in self._loaders

    def optional(self, name: str) -> Any:
        """The component ``name`` when this pipeline has one, else None."""
        return self.component(name) if self.has(name) else None

    def load(self, *names: str, progress: bool = False) -> None:
        """Load the named components now (default: segmenter and editor, and the furniture segmenter
        when there is one), with an optional bar."""
        names = names or ("segmenter", "editor", *(["furniture_segmenter"] if self.has("furniture_segmenter") else []))
        for name in _progress(names, "loading models", progress):
            self.component(name)

    @property
    def segmenter(self):
        return self.component("segmenter")

    @property
    def editor(self):
        return self.component("editor")

    @property
    def image_encoder(self):
        return self.component("image_encoder")

    @property
    def recogniser(self):
        """The chair segmenter's recogniser, or None (then only degenerate clouds are refused)."""
        return self.optional("recogniser")

    def editor_for(self, shape: Shape) -> Any:
        """The editor of the shape's category (its root label): the chair editor for a chair,
        ``editors[category]`` otherwise; InputError for a category without one, or whose editor
        speaks another vocabulary than the segmenter that made the shape."""
        category = shape.root.label
        if category != "chair" and category not in self.categories():
            raise InputError(f"no editor for a {category.replace('_', ' ')}: this pipeline edits "
                             f"{', '.join(c.replace('_', ' ') for c in self.categories())}")
        editor = self.editor if category == "chair" else self.component(f"editor:{category}")
        speaks = getattr(getattr(editor, "taxonomy", None), "name", shape.taxonomy.name)
        if speaks != shape.taxonomy.name:
            raise InputError(f"the {category.replace('_', ' ')} editor speaks the {speaks} vocabulary and the "
                             f"segmented {category.replace('_', ' ')} is in {shape.taxonomy.name}: pass an editor "
                             "trained on shapes in the segmenter's labels")
        return editor

    def image_encoder_for(self, category: str) -> Any:
        """The image encoder of a category (a root label): its own when this pipeline has one
        (``image_encoders[category]``), else the general one."""
        name = f"image_encoder:{category}"
        return self.component(name) if self.has(name) else self.image_encoder

    def categories(self) -> list[str]:
        """The root labels this pipeline has an editor for."""
        others = {k.split(":", 1)[1] for k in (*self._components, *self._loaders) if k.startswith("editor:")}
        return ["chair", *sorted(c for c in others if self.has(f"editor:{c}"))]

    def _segment_points(self, points: np.ndarray):
        """Segment upright unit-frame points (N, 3) -> (result, its recogniser or None): the furniture
        segmenter (when there is one) tells the category, unless ``self.category`` names it, and a
        chair goes on to the chair segmenter (``segmentation.routing.segment_routed``)."""
        furniture = self.optional("furniture_segmenter") if self.category != "chair" else None
        result, path = segment_routed(points, self.segmenter, furniture, self.category)
        return result, self.optional("furniture_recogniser") if path == "furniture" else self.recogniser

    # ---------------------------------------------------------------------------------- steps

    def read(self, cloud: CloudInput, where: str = "point cloud", seed: int = 0) -> PointCloud:
        """A path, an (N, 3) array or a ``PointCloud`` -> a checked ``PointCloud`` (never modified);
        a mesh file is sampled to ``mesh_points`` points, seeded by ``seed``; points with NaN or
        infinite coordinates are left out with a warning (all of them: an error)."""
        if isinstance(cloud, (str, os.PathLike)):
            result = read_cloud(cloud, points=self.mesh_points, seed=seed)
            if result.format.mesh_points and len(result) < self.min_points:
                raise PointCloudError(f"{cloud}: a mesh sampled with --points {len(result)}: at least "
                                      f"{self.min_points} points are needed")
            where = str(cloud)
        elif isinstance(cloud, PointCloud):
            result = cloud
        else:
            if hasattr(cloud, "detach"):  # a torch tensor, on any device, with or without its graph
                cloud = cloud.detach().cpu().numpy()
            if hasattr(cloud, "vertices") and hasattr(cloud, "faces"):
                raise PointCloudError(f"{where}: a mesh object; pass its file's path (sampled to mesh_points points) "
                                      "or points sampled on it")
            try:
                array = np.asarray(cloud)
            except ValueError as e:  # a ragged list
                raise PointCloudError(f"{where}: not an (N, 3) array of points ({e})") from None
            if array.ndim != 2 or array.shape[-1] != 3 or not np.issubdtype(array.dtype, np.number):
                check_points(array, self.min_points, where)  # its one-line error
            dtype = array.dtype.name if array.dtype.name in ("float32", "float64") else "float64"
            result = PointCloud(array.astype(np.float64), format=CloudFormat(point_dtype=dtype))  # written back as given
        finite = np.isfinite(result.points).all(axis=1)
        if finite.any() and not finite.all():  # a scanner's missing returns, an organised cloud's holes
            warnings.warn(f"{where}: left out {int((~finite).sum())} points with NaN or infinite coordinates",
                          stacklevel=2)
            result = result.subset(finite)
        check_points(result.points, self.min_points, where)
        return result

    def find_up(self, points: np.ndarray, seed: int = 0) -> tuple[str, dict[str, float]]:
        """(N, 3) points in their file's frame -> (their up axis, {axis: score}): the furniture
        segmenter's upright model (``segmentation.upright.find_up``); InputError without one."""
        from segmentation.upright import find_up

        return find_up(points, self.optional("furniture_segmenter"), self.optional("upright"), seed)

    def segment(self, cloud: CloudInput, seed: int = 0, up: str | None = None) -> SegmentedCloud:
        """Turn upright (``up``, default ``self.up``; ``"auto"``: ``find_up``; a named axis that
        ``find_up`` doubts, with ``check_up``: a warning, ``up_doubt``, and the axis kept), normalise, refuse
        what is not furniture (unless ``force``), segment (a seeded subsample of large clouds; the
        segmenter finds the yaw) and label every point."""
        cloud = self.read(cloud, seed=check_seed(seed))
        where = cloud.format.source or "the cloud"  # the file it was read from, if any
        read = len(cloud)  # the points as read; kept: the indices of those still in ``cloud``
        cloud, kept = self._without_strays(cloud, np.arange(read), where)
        if not self.force:
            check_furniture(cloud.points, where)
        up, up_scores, doubt = up or self.up, None, None
        found_up = up == AUTO_UP
        if found_up:
            up, up_scores = self.find_up(cloud.points, seed)
        elif self.check_up and self.optional("furniture_segmenter") is not None and self.optional("upright") is not None:
            found, up_scores = self.find_up(cloud.points, seed)
            doubt = up_doubt(up, found, up_scores)
            if doubt:
                warnings.warn(f"{where}: {doubt}", stacklevel=2)
        floor = np.zeros(len(cloud), dtype=bool) if self.keep_floor else floor_mask(cloud.points @ up_matrix(up).T)
        if floor.mean() > FLOOR_RESAMPLE_SHARE and cloud.format.mesh_points and cloud.format.source:
            points = round(cloud.format.mesh_points * min(MAX_MESH_RESAMPLE, 1 / max(1 - floor.mean(), 1e-6)))
            warnings.warn(f"{where}: a floor takes {floor.mean():.0%} of the mesh's {len(cloud)} samples: sampled "
                          f"again with {points} points (--points sets the count)", stacklevel=2)
            cloud = read_cloud(cloud.format.source, points=points, seed=seed)
            read = len(cloud)
            cloud, kept = self._without_strays(cloud, np.arange(read), where)
            floor = floor_mask(cloud.points @ up_matrix(up).T)
        if floor.any():  # the shape alone from here on: its frame, its segmentation, its edits
            warnings.warn(f"left out {floor.sum()} points of a floor under the shape (keep_floor / --keep-floor "
                          "edits them as part of it)", stacklevel=2)
            cloud, kept = cloud.subset(~floor), kept[~floor]
            check_points(cloud.points, self.min_points, where)
            cloud, kept = self._without_strays(cloud, kept, where)  # the floor's ragged edge, alone now
        upright = Frame.fit(cloud.points, up)
        unit = upright.to_unit(cloud.points)
        distinct = distinct_order(unit)  # a point repeated counted once; the file's point order changes nothing
        index = distinct[seeded_subset(len(distinct), self.max_segment_points, seed)]
        subsampled = len(index) < len(distinct)
        if subsampled:
            warnings.warn(f"{len(distinct)} distinct points: segmenting a random subset of {self.max_segment_points}; "
                          "the edits still move every point", stacklevel=2)
        result, recogniser = self._segment_points(unit[index].astype(np.float32))
        recognition = None
        features = getattr(result, "features", np.zeros(0))
        if recogniser is not None and len(features):
            recognition = recogniser.scores(features)
        if not self.force:
            try:
                if recognition is not None:
                    recogniser.check(features, where)
                check_structure(result.shape, unit[index], result.point_part, where)
            except NotFurnitureError as error:
                if found_up:
                    raise
                raise NotFurnitureError(f"{error} ({doubt})" if doubt else
                                        f"{error} (read with {up} up: if the file's up axis is another, --up names "
                                        "it and --up auto finds it)") from None
        frame = Frame.fit(cloud.points, upright.up, getattr(result, "yaw", 0.0))  # faced as the training shapes
        shape = frame.shape_to_unit(upright.shape_from_unit(result.shape))
        unit = frame.to_unit(cloud.points)
        point_part = np.full(len(unit), -1, dtype=np.int64)
        point_part[index] = np.asarray(result.point_part, dtype=np.int64)
        labelled = np.flatnonzero(point_part >= 0)
        if not len(labelled):
            point_part = nearest_leaf(shape, unit)
        elif len(labelled) < len(unit):
            point_part = spread_labels(unit, labelled, point_part[labelled])
        return SegmentedCloud(cloud, frame, shape, point_part, subsampled,
                              np.asarray(getattr(result, "yaw_scores", np.zeros(0))), recognition, up_scores,
                              int(floor.sum()), doubt, read - len(kept) - int(floor.sum()), kept)

    def _without_strays(self, cloud: PointCloud, kept: np.ndarray, where: str) -> tuple[PointCloud, np.ndarray]:
        """``cloud`` without its stray points (``segmentation.strays``: a few outliers far out would
        shrink the shape in the frame the networks see), with a warning, and ``kept`` (its points'
        indices into the cloud as read) without theirs."""
        stray = stray_mask(cloud.points)
        if stray.any():
            warnings.warn(f"{where}: left out {stray.sum()} stray points (outliers: no near neighbours)", stacklevel=3)
            cloud, kept = cloud.subset(~stray), kept[~stray]
            check_points(cloud.points, self.min_points, where)
        return cloud, kept

    def propose_deltas(self, source: Shape, n: int, seed: int = 0) -> list[ShapeDelta]:
        """``n`` deltas of ``source``: ``pool`` x n decoded from z ~ N(0, I) by its category's editor
        (``StructEdit.generate_deltas``), n of them chosen plausible and varied
        (``pipeline.proposals.choose``), another pool decoded while fewer than n are plausible (at most
        ``EXTRA_POOLS`` more); ``pool`` 1: the first n samples as they come."""
        return self.proposals(source, n, seed)[0]

    def proposals(self, source: Shape, n: int, seed: int = 0) -> tuple[list[ShapeDelta], list[str | None]]:
        """``propose_deltas`` and why each would be set aside (``pipeline.proposals``: None when it
        passes; a reason when it is shown because fewer than n of every pool decoded passed; all
        None with ``pool`` 1, which judges nothing)."""
        check_edit_count(n)
        editor = self.editor_for(source)
        if self.pool == 1:
            return editor.generate_deltas(source, n, seed), [None] * n
        deltas, picked, reasons = choose_from_pools(source, lambda count, s: editor.generate_deltas(source, count, s),
                                                    n, self.pool, seed)
        return [deltas[i] for i in picked], reasons

    def transfer_delta(self, shape_a: Shape, shape_b: Shape, shape_c: Shape) -> ShapeDelta:
        """The delta of C that the edit A -> B encodes: ``dec(enc(A, B - A) | C)``, the identity when A
        and B are the same shape (the editor's decoding of "no edit" is not quite that: its own error);
        InputError unless all three are of one category."""
        kinds = [s.root.label for s in (shape_a, shape_b, shape_c)]
        if len(set(kinds)) > 1:
            raise InputError(f"an edit transfers within one category: A, B and the shape to edit are "
                             f"{', '.join(k.replace('_', ' ') for k in kinds)}")
        shown = compute_delta(shape_a, shape_b)
        if shown.is_identity():
            nodes = shape_c.num_nodes()
            return ShapeDelta(np.full(nodes, KEEP), np.tile(IDENTITY_BOX_DELTA, (nodes, 1)))
        editor = self.editor_for(shape_c)
        return editor.decode_delta([shape_c], editor.encode_delta([shape_a], [shown]))[0]

    def apply(self, source: SegmentedCloud, deltas: Sequence[ShapeDelta], seed: int = 0,
              progress: bool = False, donors: Sequence[SegmentedCloud] = ()) -> EditResult:
        """Apply each delta to the source shape, hold its contacts (``self.contact``) and
        back-project it onto the cloud (input frame); added parts may copy the parts of ``donors``."""
        from structedit.contact import (contact_anchors, contact_tolerance, hold_contacts, on_the_floor, part_samples,
                                        touching_pairs)

        frame = source.frame
        unit_cloud = source.cloud.with_points(frame.to_unit(source.cloud.points),
                                              frame.directions_to_unit(source.cloud.normals))
        donors = [PartDonor(d.cloud.with_points(d.frame.to_unit(d.cloud.points),
                                                d.frame.directions_to_unit(d.cloud.normals)), d.point_part, d.shape)
                  for d in donors]
        spacing = point_spacing(unit_cloud.points)
        density = surface_density(unit_cloud.points, spacing)
        clouds, shapes, summaries, contacts = [], [], [], []
        if self.contact:  # once per source: its touching parts, where their points meet, every part's samples
            tolerance = contact_tolerance(spacing)
            touching = touching_pairs(source.shape, tolerance)[0]
            library = [PartDonor(unit_cloud, source.point_part, source.shape, density), *donors]
            subsets = [canonical_subset(d.cloud.points, CONTACT_POINTS, seed) for d in library]
            measured = [(d.cloud.points[k], d.point_part[k]) for d, k in zip(library, subsets)]
            anchors = contact_anchors(source.shape, *measured[0], touching)
            samples = [part_samples(d.shape, *m, seed=seed) for d, m in zip(library, measured)]
        for i, delta in enumerate(_progress(deltas, "back-projecting", progress)):
            edited, node_map = apply_delta_tracked(source.shape, delta)
            if self.contact:
                edited, report = hold_contacts(source.shape, edited, node_map, tolerance, source_pairs=touching,
                                               anchors=anchors, samples=leaf_samples(library, samples, edited, node_map))
                report.lowered = on_the_floor(source.shape, edited, tolerance)  # an edit that hangs is put down
                node_map = report.node_map
                contacts.append(report)
            out, summary = backproject(unit_cloud, source.point_part, source.shape, edited, node_map,
                                       density=density, seed=seed + i, donors=donors)
            clouds.append(out.with_points(frame.from_unit(out.points), frame.directions_from_unit(out.normals)))
            shapes.append(edited)
            summaries.append(summary)
        return EditResult(clouds, source.shape, shapes, summaries, list(deltas), source, contacts)

    # ------------------------------------------------------------------------------ use cases

    def generate(self, cloud: CloudInput, n: int = 8, seed: int = 0, progress: bool = False,
                 up: str | None = None) -> EditResult:
        """``n`` plausible edits of a cloud (``up``: its up axis, default ``self.up``)."""
        check_edit_count(n)
        seed = check_seed(seed)
        source = self.segment(cloud, seed, up)                  # 1. read, turn upright, normalise, segment
        deltas, reasons = self.proposals(source.shape, n, seed)  # 2. sample n deltas of its shape
        result = self.apply(source, deltas, seed, progress)     # 3. apply them and move the points
        result.set_aside = reasons
        return result

    def transfer(self, cloud_a: CloudInput, cloud_b: CloudInput, cloud_c: CloudInput, seed: int = 0,
                 progress: bool = False, up: str | None = None) -> EditResult:
        """The edit shown by cloud A -> cloud B, applied to cloud C (all three with up axis ``up``)."""
        seed = check_seed(seed)
        a, b = self.segment(cloud_a, seed, up), self.segment(cloud_b, seed, up)  # 1. segment the example pair
        source = self.segment(cloud_c, seed, up)                                 # 2. and the cloud to edit
        delta = self.transfer_delta(a.shape, b.shape, source.shape)      # 3. encode A -> B, decode on C
        result = self.apply(source, [delta], seed, progress, donors=[b]) # 4. apply and move the points
        result.examples = (a, b)
        return result

    def analogy(self, image_a: Any, image_b: Any, cloud: CloudInput, seed: int = 0,
                progress: bool = False, up: str | None = None) -> EditResult:
        """The edit shown by image A -> image B, applied to a cloud (up axis ``up``); the images are
        read by the image encoder of the cloud's category (``image_encoder_for``)."""
        seed = check_seed(seed)
        source = self.segment(cloud, seed, up)                            # 1. segment the cloud
        encoder = self.image_encoder_for(source.shape.root.label)
        shape_a, shape_b = encoder.predict(image_a), encoder.predict(image_b)  # 2. images -> shapes
        delta = self.transfer_delta(shape_a, shape_b, source.shape)       # 3. encode A -> B, decode on it
        result = self.apply(source, [delta], seed, progress)              # 4. apply and move the points
        result.examples = (shape_a, shape_b)
        return result

    __call__ = generate


def _progress(items, desc: str, enabled: bool):
    """``items`` wrapped in a tqdm bar on stderr that appears only after a second."""
    if not enabled:
        return items
    import sys

    from tqdm import tqdm

    return tqdm(items, desc=desc, file=sys.stderr, delay=1.0, leave=False)

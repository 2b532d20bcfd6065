"""What every explorer shares: controls, validation messages, the last good figure, rendering.

An explorer owns its state (its settings, its last good result, its matplotlib figure, its
widgets), so two explorers in one notebook never interfere: nothing here is module-level
mutable state, and figures are :class:`matplotlib.figure.Figure` objects that pyplot does not
track. ipywidgets is imported only when a widget is built, so the package imports without it
and the explorers run headless (tests call :meth:`Explorer.update` directly).
"""

from __future__ import annotations

import abc
import html
import time
from collections import OrderedDict
from collections.abc import Callable, Hashable, Mapping
from typing import TYPE_CHECKING, Any, Generic, TypeVar, cast

import numpy as np

# The package's one integer validator (issue 13): the widgets refuse what the package refuses.
from lpirl_teach.mdp import check_int_range
from lpirl_teach.plotting.grid import cell_label, heat_map, label_color
from lpirl_teach.widgets._labels import cell_labels

if TYPE_CHECKING:
    from matplotlib.artist import Artist
    from matplotlib.backends.backend_agg import FigureCanvasAgg

__all__ = ["Explorer", "RecentResults", "grid_world_from", "check_int_range", "update_heat_map"]

T = TypeVar("T")


class RecentResults(Generic[T]):
    """The last ``size`` results of one computation, by the settings they were computed from.

    An explorer keeps one per stage of its pipeline: a change then recomputes only the stages
    that depend on it, and going back to a recent setting recomputes nothing. The least
    recently used result is dropped first, which bounds the memory (a stage's result may be
    large).

    Examples
    --------
    >>> squares = RecentResults(2)
    >>> [squares.get(k, lambda: k * k) for k in (2, 3, 2, 4)]
    [4, 9, 4, 16]
    >>> squares.keys()          # 3 was used least recently: dropped
    [2, 4]
    """

    def __init__(self, size: int) -> None:
        self.size = size
        self._results: OrderedDict[Hashable, T] = OrderedDict()

    def get(self, key: Hashable, compute: Callable[[], T]) -> T:
        """The result for ``key``; ``compute()`` when there is none (an error stores nothing)."""
        if key in self._results:
            self._results.move_to_end(key)
            return self._results[key]
        result = compute()
        self._results[key] = result
        if len(self._results) > self.size:
            self._results.popitem(last=False)
        return result

    def find(self, key: Hashable) -> T | None:
        """The result for ``key`` if there is one (used: kept longer), else None."""
        if key not in self._results:
            return None
        self._results.move_to_end(key)
        return self._results[key]

    def keys(self) -> list[Hashable]:
        """The keys held, least recently used first."""
        return list(self._results)


def grid_world_from(settings: Mapping[str, Any], *, max_n: int):
    """A :class:`~lpirl_teach.envs.gridworld.GridWorld` from an explorer's settings.

    The grid world's own validation gives the messages ("noise must be a probability in
    [0, 1], got 1.5"); only the size cap is the explorer's (a live control must redraw fast).
    """
    from lpirl_teach.envs.gridworld import GridWorld

    n = check_int_range("grid size n", settings["n"], 1, max_n)
    goal = (settings["goal_row"], settings["goal_col"])
    return GridWorld(n=n, noise=settings["noise"], gamma=settings["gamma"], goal=goal)


def nice_bound(x: float) -> float:
    """The smallest of 1, 2, 2.5, 5 times a power of ten that is at least ``x`` > 0 (up to a
    rounding error: 1 + 1e-12 is 1), for colour limits that stay put while the data move.

    >>> [nice_bound(x) for x in (0.7, 1.0, 1.0000000001, 1.82, 2.4, 3.1, 7.03, 12.0)]
    [1.0, 1.0, 1.0, 2.0, 2.5, 5.0, 10.0, 20.0]
    """
    scale = 10.0 ** np.floor(np.log10(x))
    for step in (1.0, 2.0, 2.5, 5.0, 10.0):
        if x <= step * scale * (1 + 1e-9):
            return float(step * scale)
    return float(10.0 * scale)  # not reached: x < 10 * scale


def rounded_limits(low: float, high: float) -> tuple[float, float]:
    """``(low, high)`` widened to :func:`nice_bound` s: 0 stays 0 and a sign stays.

    >>> rounded_limits(-1.82, 1.82), rounded_limits(0.0, 4.19), rounded_limits(0.0, 0.0)
    ((-2.0, 2.0), (0.0, 5.0), (0.0, 0.0))
    """
    return (-nice_bound(-low) if low < 0 else low, nice_bound(high) if high > 0 else high)


def update_heat_map(ax, world, values, *, title: str, symmetric: bool = False,
                    limits: tuple[float, float] | None = None, rounded: bool = False) -> None:
    """Put new per-state ``values`` into a heat map drawn by
    :func:`lpirl_teach.plotting.grid.plot_values` on ``ax`` for the same ``world``: the cells'
    colours, their limits (the colour bar follows), the numbers written in the cells (when
    there are any; see :mod:`lpirl_teach.widgets._labels`) and the title; ``symmetric``
    centres the colour limits on 0, ``limits`` fixes them, ``rounded`` widens them to
    :func:`rounded_limits` (the colour bar, whose ticks cost a repaint of its whole panel,
    then changes only when the rounded limits do). Cheaper than drawing the panel again (no
    new ticks, text objects or colour bar).

    A constant field gets the limits (v - 1, v + 1), not a span of 1e-12 that a colour bar
    would label with a "1e-12" scale.

    Only what differs is set: a panel whose numbers did not change stays clean (matplotlib's
    ``stale``), and :meth:`Explorer.png` does not paint it again."""
    values = np.asarray(values, dtype=np.float64)
    image = heat_map(ax)
    picture = world.grid(values)
    if not np.array_equal(np.asarray(image.get_array()), picture):
        image.set_array(picture)
    low, high = (float(values.min()), float(values.max())) if limits is None else limits
    if symmetric:  # a diverging map: 0 in the middle, the sign readable from the colour
        high = max(abs(low), abs(high))
        low = -high
    if rounded:
        low, high = rounded_limits(low, high)
    if not high > low:
        low, high = low - 1.0, high + 1.0
    if image.get_clim() != (low, high):
        image.set_clim(low, high)
    cells = [s for s in range(world.n_states) if world.coords(s) not in world.walls]
    labels = cell_labels(ax)  # the numbers as one collection of outlines (see _labels)
    for marker in (t for t in ax.texts if t.get_text() == "G"):
        # plot_values writes "G" above the centre of the goal cell; follow a moved goal
        x, y = marker.get_position()
        r, c = world.goal
        if (x, y) != (c, r + (y - round(y))):
            marker.set_position((c, r + (y - round(y))))
    if labels is not None and len(labels.texts) == len(cells):
        cmap = image.get_cmap().name
        shade = np.asarray(image.norm(values[cells]), dtype=np.float64)
        labels.show([cell_label(values[s]) for s in cells],
                    [label_color(cmap, float(x)) for x in shade])
    if ax.get_title() != title:  # set_title marks the title changed even when it is the same
        ax.set_title(title)


def _canvas_png(canvas) -> bytes:
    """The canvas's current pixels as PNG bytes (fast: frames, not archives; see ``_png``)."""
    from lpirl_teach.widgets._png import rgba_png

    return rgba_png(np.asarray(canvas.buffer_rgba()))


class Explorer(abc.ABC):
    """Base class: settings -> validated -> computed -> drawn, with a message on bad input.

    Subclasses define ``DEFAULTS`` (the settings and their initial values), ``_compute``
    (settings -> a result object, raising ``ValueError``/``TypeError`` with a readable message
    on bad input) and ``_draw`` (result -> the figure), and may define ``_controls``
    (the ipywidgets controls, keyed by setting name).

    Attributes
    ----------
    settings : dict
        The last settings that computed without error.
    result : object
        The result computed from ``settings`` (the figure shows it).
    message : str
        Empty after a good update; otherwise what was wrong with the rejected value.
    figure : matplotlib.figure.Figure
        The last good figure; a rejected update leaves it untouched.
    """

    DEFAULTS: dict[str, Any] = {}
    #: Figure size in inches; the page shows it at CSS_DPI CSS pixels an inch, so its fonts
    #: have their size in points (10 pt is 13 px).
    FIGSIZE: tuple[float, float] = (10.0, 4.0)
    CSS_DPI: int = 96
    #: Device pixels per CSS pixel of the PNG: 2 is sharp on a high-density screen and, shown
    #: at its CSS size (never stretched), sharp on any other.
    PIXEL_RATIO: int = 2

    def __init__(self, **settings: Any) -> None:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        unknown = set(settings) - set(self.DEFAULTS)
        if unknown:
            raise TypeError(
                f"{type(self).__name__} got unknown settings {sorted(unknown)}; "
                f"the settings are {sorted(self.DEFAULTS)}"
            )
        from lpirl_teach.solver_output import silence_highs_banner

        silence_highs_banner()  # HiGHS's first start prints a banner into the notebook
        self.figure = Figure(figsize=self.FIGSIZE, dpi=self.CSS_DPI * self.PIXEL_RATIO,
                             layout="constrained")
        FigureCanvasAgg(self.figure)
        self.message = ""
        self.settings: dict[str, Any] = {}
        self.result: Any = None
        self.last_update_seconds = 0.0
        self._widgets: dict[str, Any] | None = None
        self._syncing = False
        self._layout_pending = False
        #: The panels' positions of each layout laid out so far (see :meth:`_layout_signature`).
        self._layouts: RecentResults[list] = RecentResults(LAYOUTS_KEPT)
        self._pending_layout: Hashable | None = None
        #: The pixels of the figure without its data (see :meth:`png`), per layout.
        self._background: np.ndarray | None = None
        #: Per axes on the canvas: the ids of the artists last painted and the area they cover.
        self._painted: dict[Any, tuple[list[int], tuple[slice, slice]]] = {}
        self._last_png: bytes | None = None
        #: Axes painted whole when they change (their ticks change with the data).
        self._whole_axes: list = []
        self.settings = dict(self.DEFAULTS)
        initial = self._adjust({**self.DEFAULTS, **settings}, settings)
        self.result = self._compute(initial)  # bad initial settings raise: a programming error
        self.settings = initial
        self._redraw(self.result)

    # --- the headless API ---------------------------------------------------------------
    def update(self, **values: Any) -> bool:
        """Apply new settings; redraw if they are valid, else keep the last good figure.

        Returns True when the settings were accepted. On a rejected value, :attr:`message`
        says what was wrong, and :attr:`settings`, :attr:`result` and :attr:`figure` keep
        their last good state.
        """
        start = time.perf_counter()
        unknown = set(values) - set(self.DEFAULTS)
        if unknown:
            raise TypeError(
                f"unknown settings {sorted(unknown)}; the settings are {sorted(self.DEFAULTS)}"
            )
        candidate = self._adjust({**self.settings, **values}, values)
        try:
            result = self._compute(candidate)
        except (ValueError, TypeError, ArithmeticError, RuntimeError) as exc:
            self.message = str(exc)
            self._show_message()
            self._sync_controls()  # the control shows the value the figure was drawn with
            self.last_update_seconds = time.perf_counter() - start
            return False
        self.settings, self.result, self.message = candidate, result, ""
        self._redraw(result)
        self._refresh()
        self.last_update_seconds = time.perf_counter() - start
        return True

    def png(self) -> bytes:
        """The current figure as PNG bytes.

        After a full redraw the figure takes the panels' positions of an earlier figure with the
        same layout (:meth:`_layout_signature`) or is laid out (:meth:`_lay_out`), then frozen,
        and a background without the data (images, meshes, texts, arrows, bars, lines, colour bars)
        is kept. Later frames repaint only the panels whose data changed since the last frame
        (matplotlib marks a changed artist ``stale``): each such panel's area is restored from
        the background and its data painted again; the other panels keep their pixels. Tick
        labels, frames and axis labels, which dominate matplotlib's drawing time, are drawn
        once per layout.
        """
        canvas = self.figure.canvas
        if self._background is None:
            if self._layout_pending:
                self._lay_out()
            self._capture_background()
        layers = self._dynamic_layers()
        dirty = self._dirty_axes(layers)
        if dirty or self._last_png is None:
            self._paint(layers, dirty)
            self._last_png = _canvas_png(canvas)
        return self._last_png

    def _lay_out(self) -> None:
        """Lay a new figure out (constrained layout, with every artist visible; nothing is
        rendered), then freeze it, and keep the panels' positions for the next figure with the
        same :meth:`_layout_signature`.

        Two passes: one pass of the constrained layout leaves the panels up to 1% of the
        figure off their place (its colour bars are placed from the first guess), enough to cut
        an axis label at the figure's edge."""
        for _ in range(2):
            self.figure.draw_without_rendering()
        self.figure.set_layout_engine("none")
        self._layout_pending = False
        if self._pending_layout is not None:
            self._layouts.get(self._pending_layout, lambda: [
                ax.get_position(original=True).frozen() for ax in self.figure.axes])

    def _layout_signature(self, result: Any) -> Hashable | None:
        """What the panels' positions depend on besides the kinds of the panels: a new figure
        with the signature of one laid out before gets its positions, without the constrained
        layout's passes (~120-400 ms). None (the default): every new figure is laid out."""
        return None

    def _reuse_layout(self, result: Any) -> None:
        """After a fresh ``_draw``: the positions of an earlier figure of the same signature and
        the same panels, or a layout to do (:meth:`_lay_out`, at the next :meth:`png`)."""
        signature = self._layout_signature(result)
        key = None if signature is None else (
            signature, tuple((type(ax).__name__, hasattr(ax, "_colorbar"))
                             for ax in self.figure.axes))
        saved = None if key is None else self._layouts.find(key)
        if saved is not None:
            self.figure.set_layout_engine("none")
            for ax, box in zip(self.figure.axes, saved, strict=True):
                ax.set_position(box)
            self._layout_pending, self._pending_layout = False, None
        else:
            self._layout_pending, self._pending_layout = True, key

    def _capture_background(self) -> None:
        """Draw the figure without its data and keep the pixels as the frames' background."""
        canvas = self.figure.canvas
        dynamic = [a for _, artists, _ in self._dynamic_layers() for a in artists]
        # A draw re-positions the titles from what is visible; keep the positions of the
        # complete figure for the frames painted later.
        # duck-typed (titles, texts): Any, as no common base class declares set_position
        positions: list[tuple[Any, Any]] = [
            (a, a.get_position()) for a in dynamic
            if hasattr(a, "get_position") and not hasattr(a, "get_subplotspec")
        ]
        for artist in dynamic:
            artist.set_visible(False)
        canvas.draw()
        self._background = np.asarray(cast("FigureCanvasAgg", canvas).buffer_rgba()).copy()
        for artist in dynamic:
            artist.set_visible(True)
        for artist, position in positions:
            artist.set_position(position)
        self._painted = {}  # nothing of the data is on the canvas now
        self._last_png = None

    def _dynamic_layers(self) -> list[tuple[Any, list[Artist], bool]]:
        """Per axes, in drawing order: (axes, the artists painted on every frame in their
        drawing order, whether the axes is painted whole). See :meth:`png`."""
        from matplotlib.collections import Collection
        from matplotlib.image import AxesImage
        from matplotlib.lines import Line2D
        from matplotlib.patches import Patch
        from matplotlib.spines import Spine
        from matplotlib.text import Text

        layers: list[tuple[Any, list[Artist], bool]] = []
        colorbar_axes = set()
        for ax in self.figure.axes:
            for mappable in [*ax.images, *ax.collections]:
                if mappable.colorbar is not None:
                    colorbar_axes.add(mappable.colorbar.ax)
        for ax in self.figure.axes:
            if ax in colorbar_axes or getattr(ax, "name", "") == "3d" or ax in self._whole_axes:
                layers.append((ax, [ax], True))  # colour bars' ticks follow the data; 3-D too
                continue
            # Legends are not repainted: their entries name no value that changes (and a
            # legend with mathtext costs ~20 ms a frame), so they stay in the background.
            # Explorers keep them where no data runs (outside the panels, or fixed places).
            kinds = (AxesImage, Text, Collection, Patch, Line2D)
            children: list[Artist] = [
                c for c in ax.get_children()
                if isinstance(c, kinds) and c is not ax.patch and not isinstance(c, Spine)
            ]
            # The frame is painted again above a heat map that reaches it, as in a full draw
            # (which draws no frame, axis or grid lines of an axes turned off).
            if ax.axison:
                children += [spine for spine in ax.spines.values() if spine.get_visible()]
            # Grid lines too, with their axis. The ticks are fixed between layouts: the ticks
            # of the last full draw.
            gridlines: set[Artist] = set()
            for axis in (ax.xaxis, ax.yaxis) if ax.axison else ():
                low, high = sorted(axis.get_view_interval())
                for locs, get_ticks in ((axis.get_majorticklocs(), axis.get_major_ticks),
                                        (axis.get_minorticklocs(), axis.get_minor_ticks)):
                    # strict: get_ticks(k) returns exactly k ticks
                    for tick, loc in zip(get_ticks(len(locs)), locs, strict=True):
                        if tick.get_loc() != loc:  # moving a tick marks it stale (changed)
                            tick.update_position(loc)
                        if tick.gridline.get_visible() and low <= loc <= high:
                            gridlines.add(tick.gridline)
            with_axis = gridlines | set(self._axis_artists(ax))
            children += [a for a in with_axis if a not in children]
            # The order of a full draw: by z-order, grid lines at their axis' (matplotlib draws
            # an axis, grid lines and all, as one artist), ties in the order of the children.
            artists = sorted(
                (c for c in children if c.get_visible()),
                key=lambda c: ax.xaxis.get_zorder() if c in with_axis else c.get_zorder(),
            )
            layers.append((ax, artists, False))
        return layers

    def _axis_artists(self, ax) -> list[Artist]:
        """Parts of ``ax``'s axes (tick marks, say) that the data can cover, to paint again
        with the data; they are painted where a full draw paints their axis."""
        return []

    def _dirty_axes(self, layers: list[tuple[Any, list[Artist], bool]]) -> set:
        """The axes to repaint: changed since the last frame (an artist of theirs ``stale``,
        added or hidden), and every axes whose area overlaps the area of one of those."""
        dirty = set()
        for ax, artists, _ in layers:
            painted = self._painted.get(ax)
            if painted is None or painted[0] != [id(a) for a in artists] or any(
                a.stale for a in artists
            ):
                dirty.add(ax)
        grown = bool(dirty)
        while grown:  # restoring one area from the background erases what overlaps it
            grown = False
            for ax, _, _ in layers:
                if ax not in dirty and any(
                    _overlap(self._painted[ax][1], self._painted[d][1])
                    for d in dirty if d in self._painted
                ):
                    dirty.add(ax)
                    grown = True
        return dirty

    def _paint(self, layers: list[tuple[Any, list[Artist], bool]], dirty: set) -> None:
        """Restore the areas of the ``dirty`` axes from the background, paint their artists,
        and remember each painted axes' artists and the area they cover."""
        assert self._background is not None  # captured by png() before any paint
        canvas = cast("FigureCanvasAgg", self.figure.canvas)
        pixels = np.asarray(canvas.buffer_rgba())
        if any(ax not in self._painted for ax in dirty):  # a first frame: everything
            pixels[...] = self._background
            dirty = {ax for ax, _, _ in layers}
        else:
            for ax in dirty:
                rows, cols = self._painted[ax][1]
                pixels[rows, cols] = self._background[rows, cols]
        renderer = canvas.get_renderer()
        for ax, artists, whole in layers:
            if ax not in dirty:
                continue
            for artist in artists:
                self.figure.draw_artist(artist)
            self._painted[ax] = ([id(a) for a in artists],
                                 _pixel_area(ax, artists, whole, renderer, pixels.shape))
            # Painted: clean until the explorer changes them. (Measuring their area, like any
            # layout query, marks some of them stale; that is not a change of the data.)
            for artist in artists:
                artist.stale = False

    def _redraw(self, result: Any) -> None:
        """Update the figure's artists in place when possible, else draw it afresh."""
        if self._update_artists(result):
            return
        self.figure.clear()
        self.figure.set_layout_engine("constrained")
        self._background = None
        self._whole_axes = []
        self._draw(result)
        self._reuse_layout(result)

    def static(self):
        """The figure at the current settings as an IPython image: the static twin of the widget."""
        from IPython.display import Image

        # shown at its CSS size (PIXEL_RATIO device pixels a CSS pixel), never at its pixel size
        return Image(data=self.png(), format="png", width=round(self.FIGSIZE[0] * self.CSS_DPI))

    def summary(self) -> str:
        """A few lines of plain text describing the current result (rounded numbers)."""
        return ""

    # --- hooks for subclasses -----------------------------------------------------------
    def _adjust(self, candidate: dict[str, Any], changed: Mapping[str, Any]) -> dict[str, Any]:
        """Settings that follow others (e.g. the goal corner when the grid grows)."""
        return candidate

    @abc.abstractmethod
    def _compute(self, settings: Mapping[str, Any]) -> Any:
        """Settings -> a result object; ``ValueError``/``TypeError`` with a message on bad input."""

    @abc.abstractmethod
    def _draw(self, result: Any) -> None:
        """Draw ``result`` on the (cleared) figure."""

    def _update_artists(self, result: Any) -> bool:
        """Update the existing artists for ``result``; False when a full redraw is needed."""
        return False

    def _controls(self, widgets) -> dict[str, Any]:
        return {}

    def _extra_widgets(self, widgets, controls: dict[str, Any]) -> list:
        """Buttons, progress bars and the like shown under the controls."""
        return []

    def _control_value(self, name: str) -> Any:
        """The value a control shows for the accepted settings."""
        return self.settings[name]

    # --- the ipywidgets front end -------------------------------------------------------
    @property
    def widget(self):
        """The ipywidgets box: controls, the message line, the summary and the figure."""
        return self._parts()["box"]

    def show(self) -> None:
        """Display the live widget (needs a running kernel to react)."""
        from IPython.display import display

        display(self.widget)

    @property
    def controls(self) -> dict[str, Any]:
        """The control widgets, keyed by setting name (built on first use)."""
        return self._parts()["controls"]

    def _parts(self) -> dict[str, Any]:
        """The widgets by name, built on first use."""
        if self._widgets is None:
            self._build_widgets()
        assert self._widgets is not None  # set by _build_widgets
        return self._widgets

    def _build_widgets(self) -> None:
        import ipywidgets as widgets

        controls = self._controls(widgets)
        for name, control in controls.items():
            control.observe(self._on_change(name), names="value")
        message = widgets.HTML(layout=widgets.Layout(min_height="1.5em"))
        summary = widgets.HTML()
        # Shown at the figure's CSS size, never stretched: PIXEL_RATIO device pixels a CSS pixel.
        width, height = (round(x * self.CSS_DPI) for x in self.FIGSIZE)
        image = widgets.Image(format="png", layout=widgets.Layout(
            width=f"{width}px", height=f"{height}px", max_width="none", object_fit="contain"))
        log = widgets.Output()
        groups = self._control_groups(widgets, controls)
        extra = self._extra_widgets(widgets, controls)
        box = widgets.VBox([*groups, *extra, message, log, summary, image],
                           layout=widgets.Layout(width=f"{max(width, 700)}px"))
        _tidy(widgets, box)
        # Names for the page (the browser tests and benchmarks find the parts by them).
        for widget, name in ((box, "explorer"), (image, "figure"), (summary, "summary"),
                             (message, "message")):
            widget.add_class(f"lpirl-{name}")
        self._widgets = {"controls": controls, "message": message, "summary": summary,
                         "image": image, "log": log, "box": box}
        self._refresh()

    def _on_change(self, name: str) -> Callable[[dict], None]:
        def handler(change: dict) -> None:
            if not self._syncing:
                self.update(**{name: change["new"]})

        return handler

    def _show_message(self) -> None:
        if self._widgets is not None:
            text = html.escape(self.message)
            self._widgets["message"].value = (
                f"<span style='color:#b00020'><b>Not applied:</b> {text}</span>"
            )

    def _control_groups(self, widgets, controls: dict[str, Any]) -> list:
        """The controls in labelled groups (``GROUPS``: title -> setting names), one row each."""
        groups = getattr(self, "GROUPS", None) or {"": list(controls)}
        rows = []
        for title, names in groups.items():
            members = [controls[name] for name in names if name in controls]
            if not members:
                continue
            label = widgets.HTML(f"<b>{html.escape(title)}</b>",
                                 layout=widgets.Layout(width="5.5em"))
            row = widgets.Layout(flex_flow="row wrap", align_items="center")
            rows.append(widgets.HBox([label, *members] if title else members, layout=row))
        return rows

    def _sync_controls(self) -> None:
        """Show the accepted settings in the controls (without calling :meth:`update`)."""
        if self._widgets is None:
            return
        self._syncing = True
        try:
            for name, control in self._widgets["controls"].items():
                value = self._control_value(name)
                if control.value != value:
                    control.value = value
        finally:
            self._syncing = False

    def _refresh(self) -> None:
        """Push the accepted settings, the summary and the new figure to the widgets."""
        if self._widgets is None:
            return
        self._sync_controls()
        self._widgets["message"].value = ""
        self._widgets["summary"].value = "<pre>" + html.escape(self.summary()) + "</pre>"
        self._widgets["image"].value = self.png()


#: Layouts (panels' positions) an explorer keeps, by signature.
LAYOUTS_KEPT = 8

#: One width for every label and every box, so that the controls line up and no label is cut.
LABEL_WIDTH = "10em"


def _tidy(widgets, box) -> None:
    """Sizes that never cut a label: buttons as wide as their text, toggle buttons on one line,
    text boxes and sliders with one label width and one box width."""
    stack = [box]
    while stack:
        w = stack.pop()
        if isinstance(w, widgets.Box):
            stack.extend(w.children)
        elif isinstance(w, widgets.Button):
            w.layout.width = "auto"
            w.layout.min_width = "max-content"
        elif isinstance(w, widgets.ToggleButtons):
            w.style.button_width = "auto"
            w.style.description_width = "initial"
            w.layout.width = "auto"
        elif isinstance(w, (widgets.FloatText, widgets.IntText, widgets.BoundedFloatText,
                            widgets.BoundedIntText, widgets.Dropdown)):
            pending = "lpirl-pending" in w._dom_classes  # a small input beside its button
            w.style.description_width = "initial" if pending else LABEL_WIDTH
            w.layout.width = "10em" if pending else "17em"
        elif isinstance(w, (widgets.FloatSlider, widgets.IntSlider)):
            w.style.description_width = LABEL_WIDTH
            w.layout.width = "26em"


def grid_layout_signature(world) -> tuple:
    """The layout signature of a figure of grid panels (:meth:`Explorer._layout_signature`):
    the digits of the largest row and column label, the only text of the panels whose width
    follows the grid (sizes up to 10 share one layout, 11 and up another)."""
    return ("grid", len(str(world.n - 1)))


def layout_key(world) -> tuple:
    """What fixes the frame of a grid world's panels (not its noise, discount or goal)."""
    return (world.n, world.walls)


def clear_data(ax) -> None:
    """Remove the data artists of ``ax`` (arrows, patches, texts other than titles, lines),
    keeping its frame, ticks and labels, so that a plotting function can draw on it again."""
    from matplotlib.collections import Collection
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch
    from matplotlib.text import Text

    titles = {ax.title, getattr(ax, "_left_title", None), getattr(ax, "_right_title", None)}
    for child in list(ax.get_children()):
        if child is ax.patch or child in titles:
            continue
        if isinstance(child, (Collection, Line2D, Text)) or (
            isinstance(child, Patch) and child.get_gid()
        ):
            child.remove()


#: Pixels added around each painted area: a tick mark's stroke (0.8 pt, 2 px at 2x) and
#: antialiasing reach 1-3 px past the extents matplotlib reports.
AREA_MARGIN_PX = 5


def _pixel_area(ax, artists: list, whole: bool, renderer, shape: tuple) -> tuple[slice, slice]:
    """The rows and columns of the canvas that ``artists`` of ``ax`` cover: the axes' box,
    widened by what is drawn outside it (titles, unclipped texts, a whole axes' tick labels),
    plus a margin for antialiasing and line widths (extents leave out half a stroke)."""
    from matplotlib.spines import Spine
    from matplotlib.transforms import Bbox

    boxes = [ax.get_tightbbox(renderer) if whole else ax.bbox]
    # An artist clipped (to the axes' box or patch, as matplotlib clips what it adds to an
    # axes) stays inside the axes' box, and the spines lie on it (measuring them measures the
    # tick labels: 12 ms a frame); the rest (titles, most texts) is measured.
    boxes += [a.get_window_extent(renderer) for a in artists if not whole
              and not isinstance(a, Spine) and not (
                  a.get_clip_on() and (a.get_clip_box() is not None
                                       or a.get_clip_path() is not None))]
    box = Bbox.union([b for b in boxes if b is not None and b.width >= 0 and b.height >= 0])
    height, width = shape[:2]
    margin = AREA_MARGIN_PX
    top = max(0, int(np.floor(height - box.y1)) - margin)  # display y runs up, rows run down
    bottom = min(height, int(np.ceil(height - box.y0)) + margin)
    left = max(0, int(np.floor(box.x0)) - margin)
    right = min(width, int(np.ceil(box.x1)) + margin)
    return slice(top, bottom), slice(left, right)


def _overlap(a: tuple[slice, slice], b: tuple[slice, slice]) -> bool:
    """Whether two (rows, columns) areas of the canvas share a pixel."""
    return all(p.start < q.stop and q.start < p.stop for p, q in zip(a, b, strict=True))

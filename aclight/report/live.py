"""The live view of ``aclight watch`` and ``aclight capture``: the light table of the latest
dump of the world, fitted to the terminal's height, and a status line. ``live.follow``
reports what it read as a ``WatchStatus``; ``WatchScreen`` draws each one. Nothing here
prints outside the console it is given."""

from __future__ import annotations

from rich.console import Console, ConsoleOptions, Group, RenderResult
from rich.live import Live
from rich.segment import Segment
from rich.text import Text

from ..live import WatchStatus
from .capture import (
    frame_header, frame_title, hidden_lights_note, hit_line, lights_table, lights_table_part, other_contents,
    path_summary, waiting_for_log,
)


class WatchView:
    """The watch screen, fitted to the console's height when it is drawn: the summary and
    the status lines always, the light table whole if it fits, else compact (every
    dynamic light and as many static ones as fit, in slot order)."""

    def __init__(self, status: WatchStatus) -> None:
        self.status = status
        self._drawn: dict[tuple, list[Segment]] = {}

    def __rich_console__(self, console: Console, options: ConsoleOptions) -> RenderResult:
        key = (options.max_width, options.size.height, console.is_terminal)
        if key not in self._drawn:
            items = self.items(console, options)
            lines = console.render_lines(Group(*items), options.update(height=None), pad=False)
            segments: list[Segment] = []
            for line in lines:
                segments += line
                segments.append(Segment.line())
            self._drawn[key] = segments
        yield from self._drawn[key]

    def footer(self) -> list:
        s = self.status
        items: list = []
        if s.last is not None and s.last is not s.shown:
            items.append(hit_line(s.last))
        if s.note:
            items.append(Text(s.note, style="yellow"))
        counts = f"{s.frames} frame{'' if s.frames == 1 else 's'}"
        if s.earlier:
            counts += f" ({s.earlier} before the log restarted)"
        problems = f"{s.problems} problem{'' if s.problems == 1 else 's'}"
        line = Text(f"{s.state} {s.source}: {counts}, {problems}", style="dim")
        if s.state == "following":
            line.append(" — Ctrl-C stops")
        items.append(line)
        return items

    def items(self, console: Console, options: ConsoleOptions) -> list:
        s = self.status
        if s.waited is not None:
            return [waiting_for_log(s.source, s.waited, s.wait)]
        frame = s.shown
        if frame is None:
            return [Text("waiting for the first complete dump…", style="dim"), *self.footer()]
        bottom = [frame_header(frame), path_summary(frame)]
        extra = other_contents(frame)
        if extra is not None:
            bottom.append(extra)
        bottom += self.footer()
        full = [lights_table(frame, s.source), *bottom]
        if not console.is_terminal:
            return full  # no screen to fit: the whole table
        measure = options.update(height=None)

        def height(parts: list) -> int:
            return len(console.render_lines(Group(*parts), measure, pad=False))

        budget = max(1, options.size.height - 1)  # the line the cursor rests on
        if height(full) <= budget:
            return full
        room = budget - height(bottom)
        statics = [light for light in frame.lights if light.list == "static"]
        others = [light for light in frame.lights if light.list != "static"]

        def part(k: int) -> list:
            hidden = statics[k:]
            items: list = [lights_table_part(frame, statics[:k] + others, s.source)]
            if hidden:
                items.append(hidden_lights_note(hidden))
            return items

        every = part(len(statics))  # all of them, without the legend
        if height(every) <= room:
            return every + bottom
        k = max(0, min(len(statics) - 1, room - height(part(0))))  # a row a light
        while k > 0 and height(part(k)) > room:
            k -= 1
        chosen = part(k)
        if height(chosen) > room:  # not even the dynamic lights: the title and a note
            chosen = [
                Text(frame_title(frame, s.source), style="bold"),
                hidden_lights_note(frame.lights),
            ]
        return chosen + bottom


class WatchScreen:
    """A terminal screen that shows the latest ``WatchStatus`` (``rich.live.Live``, 8 redraws a
    second at most): ``with WatchScreen(console) as screen: screen.update(status)``."""

    def __init__(self, console: Console | None = None) -> None:
        self.console = console
        self._live: Live | None = None

    def __enter__(self) -> WatchScreen:
        return self

    def update(self, status: WatchStatus, refresh: bool = True) -> None:
        if self._live is None:  # started with the first status: there is nothing to show before
            self._live = Live(WatchView(status), console=self.console, refresh_per_second=8)
            self._live.start()
        else:
            self._live.update(WatchView(status), refresh=refresh)

    def __exit__(self, *exc) -> None:
        if self._live is not None:
            self._live.stop()
            if not self._live.console.is_terminal:
                # off a terminal Live writes its last screen once, with no line end: what is
                # printed next (an error, cdb's words) would run on from it
                self._live.console.line()
            self._live = None

"""The workbench's commands: new drive, import and export a design file, analyse, optimize, check, report.

The long requests (optimize, check, report) run on a thread while a timer keeps
the status bar current, so FreeCAD stays responsive; their results are applied
on FreeCAD's own thread. The summaries go to the report view.
"""

import os
import tempfile
import threading
import time

import FreeCAD as App
import FreeCADGui as Gui
from PySide import QtCore, QtGui

from . import ICONS, service
from .client import ServiceError
from .drive import HarmonicDrive, export_design, import_design, make_drive, tables_of

FILES = "hdcad design files (*.toml)"


def _drive_of(obj):
    if getattr(getattr(obj, "Proxy", None), "Type", None) == HarmonicDrive.Type:
        return obj
    for parent in getattr(obj, "InList", []):
        if getattr(getattr(parent, "Proxy", None), "Type", None) == HarmonicDrive.Type:
            return parent
    return None


def selected_drive():
    """The harmonic drive selected (or the drive of a selected part)."""
    for obj in Gui.Selection.getSelection():
        drive = _drive_of(obj)
        if drive is not None:
            return drive
    drives = [o for o in (App.ActiveDocument.Objects if App.ActiveDocument else []) if _drive_of(o) is o]
    if len(drives) == 1:
        return drives[0]
    raise ServiceError("select a harmonic drive first", "design")


def _status(text):
    Gui.getMainWindow().statusBar().showMessage(text)


def _report_view(text):
    for line in text.rstrip().splitlines():  # a line a message: the console cuts a long message short
        App.Console.PrintMessage(line + "\n")
    view = Gui.getMainWindow().findChild(QtGui.QDockWidget, "Report view")
    if view is not None:
        view.show()


def _failed(err):
    App.Console.PrintError(f"hdcad: {err}\n")
    QtGui.QMessageBox.warning(Gui.getMainWindow(), "hdcad", str(err))


class _Background:
    """One service request on a thread; the status bar shows its progress; done(reply) runs on FreeCAD's thread."""

    running = None

    def __init__(self, what, op, done, **arguments):
        if _Background.running is not None:
            raise ServiceError(f"hdcad is busy: {_Background.running.what}")
        self.what, self.done, self.state = what, done, {"progress": None, "reply": None, "error": None}
        self.start = time.perf_counter()

        def work():
            try:
                self.state["reply"] = service().request(op, progress=self._progress, **arguments)
            except ServiceError as err:
                self.state["error"] = err

        self.thread = threading.Thread(target=work, daemon=True)
        self.timer = QtCore.QTimer()
        self.timer.timeout.connect(self._tick)
        _Background.running = self
        self.thread.start()
        self.timer.start(250)

    def _progress(self, generation, total):
        self.state["progress"] = (generation, total)

    def _tick(self):
        seconds = time.perf_counter() - self.start
        if self.thread.is_alive():
            step = self.state["progress"]
            done = f"generation {step[0]}/{step[1]}, " if step else ""
            _status(f"hdcad {self.what}: {done}{seconds:.0f} s")
            return
        self.timer.stop()
        _Background.running = None
        if self.state["error"] is not None:
            _status(f"hdcad {self.what}: failed")
            _failed(self.state["error"])
            return
        try:
            self.done(self.state["reply"])
        except ServiceError as err:
            _failed(err)
            return
        _status(f"hdcad {self.what}: done in {seconds:.1f} s")  # after the result's own messages


class _Command:
    menu = tip = icon = ""  # icon: its file in icons/
    needs_drive = True

    def GetResources(self):
        return {"Pixmap": os.path.join(ICONS, self.icon), "MenuText": self.menu, "ToolTip": self.tip}

    def IsActive(self):
        return App.ActiveDocument is not None or not self.needs_drive

    def Activated(self):
        try:
            self.run()
        except ServiceError as err:
            _failed(err)


class NewDrive(_Command):
    menu, tip, needs_drive = "New drive", "A harmonic drive from a design file or a template", False
    icon = "new-drive.svg"

    def run(self):
        start = service().request("templates")["folder"]
        path, _ = QtGui.QFileDialog.getOpenFileName(Gui.getMainWindow(), "hdcad: new drive", start, FILES)
        if not path:
            return
        doc = App.ActiveDocument or App.newDocument()
        make_drive(doc, path)
        Gui.SendMsgToActiveView("ViewFit")


class ImportDesign(_Command):
    menu, tip = "Import design file", "Set the selected drive's properties from a design file"
    icon = "import-design.svg"

    def run(self):
        drive = selected_drive()
        path, _ = QtGui.QFileDialog.getOpenFileName(Gui.getMainWindow(), "hdcad: import", drive.source_file, FILES)
        if path:
            import_design(drive, path)
            drive.Document.recompute()


class ExportDesign(_Command):
    menu, tip = "Export design file", "Write the selected drive's properties as a design file"
    icon = "export-design.svg"

    def run(self):
        drive = selected_drive()
        start = drive.source_file or f"{drive.design_name}.toml"
        path, _ = QtGui.QFileDialog.getSaveFileName(Gui.getMainWindow(), "hdcad: export", start, FILES)
        if path:
            _report_view(f"design written to {export_design(drive, path)}")


class Analyse(_Command):
    menu, tip = "Analyse", "The meshing analysis (hdcad analyze) in the report view"
    icon = "analyse.svg"

    def run(self):
        drive = selected_drive()
        reply = service().request("analyze", tables=tables_of(drive), name=drive.design_name)
        _report_view(reply["text"])


class Optimize(_Command):
    menu, tip = "Optimize", "hdcad optimize: the best meshing parameters, written back to the drive"
    icon = "optimize.svg"

    def run(self):
        drive = selected_drive()

        def done(reply):
            drive.Proxy.set_tables(drive, reply)
            _report_view(reply["text"])
            drive.Document.recompute()

        _Background("optimize", "optimize", done, tables=tables_of(drive), name=drive.design_name)


class Check(_Command):
    menu, tip = "Check", "hdcad check: interference and backlash on the solids, in the report view"
    icon = "check.svg"

    def run(self):
        drive = selected_drive()
        _Background("check", "check", lambda reply: _report_view(reply["text"]), tables=tables_of(drive),
                    name=drive.design_name)


class Report(_Command):
    menu, tip = "Design review report", "hdcad report: the design review, opened in FreeCAD's browser"
    icon = "report.svg"

    def run(self):
        drive = selected_drive()
        path = os.path.join(tempfile.mkdtemp(prefix="hdcad-report-"), f"{drive.design_name or 'drive'}.html")

        def done(reply):
            try:
                import WebGui

                WebGui.openBrowser(reply["path"])
            except ImportError:
                QtGui.QDesktopServices.openUrl(QtCore.QUrl.fromLocalFile(reply["path"]))
            _report_view(f"design review report: {reply['path']}")

        _Background("report", "report", done, tables=tables_of(drive), name=drive.design_name, path=path)


COMMANDS = {
    "hdcad_NewDrive": NewDrive, "hdcad_ImportDesign": ImportDesign, "hdcad_ExportDesign": ExportDesign,
    "hdcad_Analyse": Analyse, "hdcad_Optimize": Optimize, "hdcad_Check": Check, "hdcad_Report": Report,
}


#: Fewer decimals than this in FreeCAD's display hide the meshing parameters' digits (x1 = 2.5952 shows as 2.60).
DECIMALS = 4


def initialize(workbench):
    """Register the commands and put them in the workbench's toolbar and menu."""
    for name, command in COMMANDS.items():
        if name not in Gui.listCommands():
            Gui.addCommand(name, command())
    workbench.appendToolbar("hdcad", list(COMMANDS))
    workbench.appendMenu("hdcad", list(COMMANDS))
    # the property editor rounds every float to the user's decimals; the values themselves are exact
    decimals = App.ParamGet("User parameter:BaseApp/Preferences/Units").GetInt("Decimals", 2)
    if decimals < DECIMALS:
        App.Console.PrintWarning(
            f"hdcad: the property editor shows {decimals} decimals, so x1 = 2.5952 reads 2.60 (the value itself is "
            f"exact); for the meshing parameters set Edit > Preferences > General > Units > Number of decimals to 6 "
            f"and restart FreeCAD\n")

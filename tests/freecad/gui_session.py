"""Run by FreeCAD's GUI (under xvfb-run) from tests/test_freecad.py: the workbench's toolbar and commands.

The file dialogs answer with the test's files and the message boxes and FreeCAD's browser are recorded
instead of shown; everything else is FreeCAD's own. Writes what it saw as JSON, and the screenshot.
"""

import json
import os
import time

import FreeCAD as App
import FreeCADGui as Gui
from PySide import QtCore, QtGui

settings = json.loads(os.environ["HDCAD_FREECAD_TEST"])
seen = {"messages": [], "status": [], "browser": []}


def record_status(message):
    """Every message the status bar shows, as it shows it (its signal, not a poll that could miss one)."""
    if message and (not seen["status"] or seen["status"][-1] != message):
        seen["status"].append(message)


Gui.getMainWindow().statusBar().messageChanged.connect(record_status)


def wait_for_background(limit=600):
    import hdcad_freecad.gui as gui

    start = time.perf_counter()
    while gui._Background.running is not None and time.perf_counter() - start < limit:
        QtGui.QApplication.processEvents()
        time.sleep(0.2)
    if gui._Background.running is not None:  # a slow machine fails the session, never passes it half-done
        raise TimeoutError(f"the background job still ran after {limit} s")
    for _ in range(20):
        QtGui.QApplication.processEvents()


def settle():
    for _ in range(20):
        QtGui.QApplication.processEvents()


def screenshot(path):
    """The main window with its 3D view: Qt's grab leaves an OpenGL view blank, so the view is rendered
    by FreeCAD (offscreen, at the view's size) and painted into its place."""
    window = Gui.getMainWindow()
    picture = window.grab()
    views = [w for w in window.findChildren(QtGui.QWidget)
             if w.metaObject().className() == "QOpenGLWidget" and w.isVisible()]  # fmt: skip
    viewer = max(views, key=lambda w: w.width() * w.height())
    rendered = path + ".view.png"
    Gui.activeDocument().activeView().saveImage(rendered, viewer.width(), viewer.height(), "White")
    painter = QtGui.QPainter(picture)
    painter.drawImage(viewer.mapTo(window, QtCore.QPoint(0, 0)), QtGui.QImage(rendered))
    painter.end()
    os.remove(rendered)
    picture.save(path)


def report_view():
    return Gui.getMainWindow().findChild(QtGui.QDockWidget, "Report view").widget().toPlainText()


try:
    QtGui.QFileDialog.getOpenFileName = staticmethod(lambda *args, **kw: (settings["template"], ""))
    QtGui.QMessageBox.warning = staticmethod(lambda parent, title, text, *args: seen["messages"].append(text))
    import WebGui

    WebGui.openBrowser = lambda path: seen["browser"].append(path)

    Gui.activateWorkbench("HdcadWorkbench")
    seen["workbench"] = Gui.activeWorkbench().name()
    settle()
    seen["activated"] = report_view()
    bar = Gui.getMainWindow().findChild(QtGui.QToolBar, "hdcad")
    seen["toolbar"] = [a.text() for a in bar.actions()] if bar is not None else None
    # each button's icon as FreeCAD drew it: its pixels' digest, and whether any are drawn
    import hashlib

    def drawn(action):
        image = action.icon().pixmap(32, 32).toImage()
        pixels = [image.pixel(x, y) for y in range(image.height()) for x in range(image.width())]
        return [hashlib.sha1(repr(pixels).encode()).hexdigest(), any(p >> 24 for p in pixels)]  # any opaque pixel

    seen["icons"] = {a.text(): drawn(a) for a in bar.actions()} if bar is not None else None
    menu = [m for m in Gui.getMainWindow().menuBar().actions() if m.text().replace("&", "") == "hdcad"]
    seen["menu"] = [a.text() for a in menu[0].menu().actions()] if menu else None

    saved = App.openDocument(settings["fcstd"])  # made and saved without the GUI
    seen["saved_tree"] = {o.Name: [c.Name for c in o.ViewObject.Proxy.claimChildren()]
                          for o in saved.Objects if hasattr(o, "property_keys")}  # fmt: skip
    App.closeDocument(saved.Name)

    App.newDocument("drive")
    Gui.runCommand("hdcad_Analyse")  # a document without a drive: the command says what it needs
    settle()
    seen["without_drive"], seen["messages"] = seen["messages"], []
    Gui.runCommand("hdcad_NewDrive")
    drive = [o for o in App.ActiveDocument.Objects if getattr(getattr(o, "Proxy", None), "Type", "") ==
             "hdcad::HarmonicDrive"][0]  # fmt: skip
    seen["new"] = {"state": list(drive.State), "status": drive.getStatusString()}
    Gui.Selection.addSelection(drive)

    Gui.runCommand("hdcad_Analyse")
    settle()
    seen["analyse"] = report_view()

    start = time.perf_counter()
    Gui.runCommand("hdcad_Optimize")
    wait_for_background()
    seen["optimize_seconds"] = time.perf_counter() - start
    seen["optimized"] = {"state": list(drive.State), "status": drive.getStatusString(),
                         "mesh": {k: getattr(drive, k) for k in ("x1", "x2", "h1", "h2", "w", "c")},
                         "volumes": [c.Shape.Volume for c in drive.Group],
                         "colors": [list(c.ViewObject.ShapeColor)[:3] for c in drive.Group],
                         "children": [c.Name for c in drive.ViewObject.Proxy.claimChildren()]}  # fmt: skip
    seen["optimize_report"] = report_view()

    Gui.runCommand("hdcad_Check")
    wait_for_background()
    seen["check_report"] = report_view()

    Gui.runCommand("hdcad_Report")
    wait_for_background()

    seen["report_file"] = os.path.getsize(seen["browser"][0]) if seen["browser"] else None

    # the optimum's properties written as a design file through the export command's file dialog
    QtGui.QFileDialog.getSaveFileName = staticmethod(lambda *args, **kw: (settings["exported"], ""))
    Gui.runCommand("hdcad_ExportDesign")
    settle()
    seen["export_report"] = report_view()

    # the screenshot: the optimum's analysis in the report view, the parts in the tree, seen from the open end
    Gui.runCommand("hdcad_Analyse")
    window = Gui.getMainWindow()
    window.resize(1400, 900)
    for sub in window.findChild(QtGui.QMdiArea).subWindowList():
        if "Start" in sub.windowTitle():
            sub.close()
    for tree in window.findChildren(QtGui.QTreeWidget):
        tree.expandAll()
    for editor in window.findChildren(QtGui.QTreeView):  # the property view: the gear data and the mesh open
        if editor.metaObject().className() == "Gui::PropertyEditor::PropertyEditor":
            model = editor.model()
            for row in range(model.rowCount()):
                index = model.index(row, 0)
                editor.setExpanded(index, model.data(index) in ("gear", "mesh"))
    view = Gui.activeDocument().activeView()
    view.setCameraOrientation(App.Rotation(App.Vector(1, 0, 0), 145).multiply(App.Rotation(App.Vector(0, 0, 1), 20)))
    view.fitAll()
    settle()
    screenshot(settings["screenshot"])

    # another design file read into the same drive through the import command's file dialog
    QtGui.QFileDialog.getOpenFileName = staticmethod(lambda *args, **kw: (settings["imported"], ""))
    Gui.runCommand("hdcad_ImportDesign")
    wait_for_background()
    seen["imported"] = {"state": list(drive.State), "status": drive.getStatusString(), "source": drive.source_file,
                        "mesh": {k: getattr(drive, k) for k in ("x1", "x2", "h1", "h2", "w", "c")}}  # fmt: skip
except Exception:
    import traceback

    seen["error"] = traceback.format_exc()
with open(settings["out"], "w") as handle:
    json.dump(seen, handle)
os._exit(0)

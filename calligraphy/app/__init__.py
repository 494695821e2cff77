"""The page: ``python -m calligraphy.app`` serves it on localhost (gradio).  Draw a stroke, give a
stroke image, a character image with its character, or a line of text; choose the method and the
writer; see the target and the written image, the IoU and the arm writing it, and download every
file the write wrote.  Each write is write.py's (``calligraphy.app.request``); the layout is
``calligraphy.app.page``."""

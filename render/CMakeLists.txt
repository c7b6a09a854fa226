dsag_library(render
  SOURCES camera.cc renderer.cc chart.cc gif_writer.cc
  DEPS dsag_core opencv_core opencv_imgproc opencv_imgcodecs opencv_videoio GIF::GIF)
target_include_directories(dsag_render SYSTEM PUBLIC ${OpenCV_INCLUDE_DIRS})

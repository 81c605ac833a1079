cubedagger_add_test(scoop_tests
  SOURCES test_scoop_robot.cpp test_scoop_expert.cpp test_sim_camera.cpp
  LIBS cubedagger::scoop
  LABELS devices scoop
  TIMEOUT 300)

# The same library with no EGL driver to be found: failures must be messages with the fix.
cubedagger_add_test(scoop_no_egl_tests
  SOURCES test_no_egl.cpp
  LIBS cubedagger::scoop
  LABELS devices scoop
  ENV "__EGL_VENDOR_LIBRARY_FILENAMES=/nonexistent/no_egl_vendor.json"
  TIMEOUT 120)

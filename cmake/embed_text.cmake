# Generates a header holding every plotting script of src/io/plots as a raw string, so the
# program carries its own plots. Run at build time (script mode): -DOUT=... -DSCRIPTS=a.py|b.py
set(body "#pragma once\n// Generated from src/io/plots/*.py by cmake/embed_plots.cmake. Do not edit.\nnamespace nlrheo::io {\nstruct EmbeddedScript { const char* name; const char* text; };\ninline constexpr EmbeddedScript kPlotScripts[] = {\n")
string(REPLACE "|" ";" SCRIPTS "${SCRIPTS}")
foreach(script IN LISTS SCRIPTS)
  get_filename_component(name ${script} NAME_WE)
  file(READ ${script} text)
  string(APPEND body "  {\"${name}\", R\"nlrheo_py(${text})nlrheo_py\"},\n")
endforeach()
string(APPEND body "};\n}  // namespace nlrheo::io\n")
file(WRITE ${OUT}.tmp "${body}")
file(COPY_FILE ${OUT}.tmp ${OUT} ONLY_IF_DIFFERENT)

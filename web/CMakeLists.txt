# web/: what browsers load from orientd's --http-root: the live 3D viewer (index.html, viewer.js,
# viewer.css), orient.js, the JavaScript client it imports, and blake2b.js, which orient.js
# imports. Installed where orientd's --http-root looks by default (PREFIX/share/orientd/web);
# three.js comes from Debian's libjs-three, which orientd serves at /three/. it_viewer checks
# that every file these files load is in this list.
install(FILES index.html viewer.js viewer.css orient.js blake2b.js
  DESTINATION ${CMAKE_INSTALL_DATADIR}/orientd/web)

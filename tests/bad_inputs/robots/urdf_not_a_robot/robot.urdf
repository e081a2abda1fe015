<?xml version="1.0"?>
<sdf version="1.6"/>

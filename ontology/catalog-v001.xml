<?xml version="1.0" encoding="UTF-8" standalone="no"?>
<!-- Lets Protégé resolve the owl:imports of the PMK release to these local files. -->
<catalog prefer="public" xmlns="urn:oasis:names:tc:entity:xmlns:xml:catalog">
    <group id="pmk-net" prefer="public" xml:base="">
        <uri id="ieee1872-stub" name="https://w3id.org/pmk-net/ieee1872-stub" uri="ieee1872-stub.ttl"/>
        <uri id="pmk" name="https://w3id.org/pmk-net/pmk" uri="pmk.ttl"/>
        <uri id="pmk-version" name="https://w3id.org/pmk-net/pmk/0.1.0" uri="pmk.ttl"/>
        <uri id="ioclab" name="https://w3id.org/pmk-net/ioclab" uri="ioclab.ttl"/>
        <uri id="ioclab-version" name="https://w3id.org/pmk-net/ioclab/0.1.0" uri="ioclab.ttl"/>
        <uri id="ioclab-tasks" name="https://w3id.org/pmk-net/ioclab-tasks" uri="ioclab-tasks.ttl"/>
        <uri id="ioclab-tasks-version" name="https://w3id.org/pmk-net/ioclab-tasks/0.1.0" uri="ioclab-tasks.ttl"/>
    </group>
</catalog>
